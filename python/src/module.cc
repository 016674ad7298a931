// The Python binding of mvfilter (pybind11): NumPy in and out, the C++ names kept, errors as
// mvfilter.InvalidInput (a ValueError), the GIL released around the work.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mvfilter/matching.h"
#include "mvfilter/select.h"
#include "mvfilter/sequence.h"

namespace py = pybind11;

namespace mvfilter {
namespace python {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// An array-like of real numbers: NumPy's integer and floating dtypes (bool, complex, strings
// and objects are refused, not converted), as doubles.
Array to_real_array(const py::handle& obj, const std::string& name, const char* shape) {
  const py::array raw = py::array::ensure(obj);
  if (!raw) throw InvalidInput(name + " must be an array of numbers of shape " + shape);
  const char kind = raw.dtype().kind();
  if (kind != 'i' && kind != 'u' && kind != 'f')
    throw InvalidInput(name + " must hold real numbers (an integer or floating dtype), got dtype " +
                       std::string(py::str(raw.dtype())));
  return Array::ensure(raw);
}

// Points from an (N, 2) array-like of any real dtype, or a list of pairs; an empty array or
// list of any shape is zero points. The copy into Eigen's point list is the only one.
Points2 to_points(const py::handle& obj, const char* name) {
  const py::array raw = py::array::ensure(obj);
  if (raw && raw.size() == 0 && raw.ndim() <= 2 &&
      (raw.ndim() < 2 || raw.shape(1) == 2 || raw.shape(1) == 0))
    return {};  // a matcher that found nothing: [], np.float32([]), zeros((0, 2))
  const Array a = to_real_array(raw ? py::handle(raw) : obj, name, "(N, 2)");
  if (a.ndim() != 2 || a.shape(1) != 2)
    throw InvalidInput(std::string(name) + " must have shape (N, 2), got " +
                       std::string(py::str(a.attr("shape"))));
  Points2 points(static_cast<std::size_t>(a.shape(0)));
  const double* data = a.data();
  for (std::size_t i = 0; i < points.size(); ++i) points[i] = Point2(data[2 * i], data[2 * i + 1]);
  return points;
}

// options=None gives T's defaults; anything but a T is a TypeError naming the class.
template <typename T>
T to_options(const py::object& obj, const char* class_name) {
  if (obj.is_none()) return T();
  if (!py::isinstance<T>(obj))
    throw py::type_error(std::string("options must be an mvfilter.") + class_name +
                         " or None, got " +
                         std::string(py::str(py::type::of(obj).attr("__name__"))));
  return obj.cast<T>();
}

Eigen::Matrix3d to_intrinsics(const py::handle& obj, const char* name = "K") {
  const Array a = to_real_array(obj, name, "(3, 3)");
  if (a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3)
    throw InvalidInput(std::string(name) + " must be a 3x3 array of numbers");
  Eigen::Matrix3d K;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) K(r, c) = a.at(r, c);
  return K;
}

std::vector<double> to_vector(const py::handle& obj, const char* name) {
  if (obj.is_none()) return {};
  const Array a = to_real_array(obj, name, "(N,)");
  if (a.ndim() != 1) throw InvalidInput(std::string(name) + " must be a 1-D array");
  return std::vector<double>(a.data(), a.data() + a.shape(0));
}

py::array_t<double> points_array(const Points2& p) {
  py::array_t<double> a({static_cast<py::ssize_t>(p.size()), py::ssize_t{2}});
  double* out = a.mutable_data();
  for (std::size_t i = 0; i < p.size(); ++i) {
    out[2 * i] = p[i].x();
    out[2 * i + 1] = p[i].y();
  }
  return a;
}

template <typename T>
py::array_t<T> array_of(const std::vector<T>& v) {
  return py::array_t<T>(static_cast<py::ssize_t>(v.size()), v.data());
}

// A Mask (0 / 1 per match) as a bool array.
py::array_t<bool> mask_array(const Mask& mask) {
  py::array_t<bool> a(static_cast<py::ssize_t>(mask.size()));
  bool* out = a.mutable_data();
  for (std::size_t i = 0; i < mask.size(); ++i) out[i] = mask[i] != 0;
  return a;
}

template <int R, int C>
py::array_t<double> matrix_array(const Eigen::Matrix<double, R, C>& m) {
  py::array_t<double> a(C == 1 ? std::vector<py::ssize_t>{R} : std::vector<py::ssize_t>{R, C});
  double* out = a.mutable_data();
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) out[r * C + c] = m(r, c);
  return a;
}

// An 8-bit image from a NumPy array as cv2.imread returns it: (H, W) grey or (H, W, 3) BGR.
cv::Mat to_image(const py::handle& obj, const char* name) {
  if (obj.is_none()) return cv::Mat();
  const auto a = py::array_t<std::uint8_t, py::array::c_style>::ensure(obj);
  if (!a || !(a.ndim() == 2 || (a.ndim() == 3 && (a.shape(2) == 3 || a.shape(2) == 1))))
    throw InvalidInput(std::string(name) +
                       " must be a uint8 array of shape (H, W) or (H, W, 3), as cv2.imread gives");
  const int type = a.ndim() == 2 || a.shape(2) == 1 ? CV_8UC1 : CV_8UC3;
  // A copy: the array may be released once the GIL is.
  return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), type,
                 const_cast<std::uint8_t*>(a.data()))
      .clone();
}

// prior_pose: None or a pair (R, t), a 3x3 and a 3-vector of numbers.
std::optional<Pose> to_pose(const py::object& obj) {
  if (obj.is_none()) return std::nullopt;
  const char* contract = "prior_pose must be None or a pair (R, t): a 3x3 array and 3 numbers";
  if (!py::isinstance<py::sequence>(obj) || py::len(obj) != 2) throw InvalidInput(contract);
  const py::sequence pair = obj.cast<py::sequence>();
  const Array R = to_real_array(pair[0], "prior_pose's R", "(3, 3)");
  const Array t = to_real_array(pair[1], "prior_pose's t", "(3,)");
  if (R.ndim() != 2 || R.shape(0) != 3 || R.shape(1) != 3 || t.ndim() != 1 || t.shape(0) != 3)
    throw InvalidInput(contract);
  Pose pose;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pose.R(r, c) = R.at(r, c);
    pose.t(r) = t.at(r);
  }
  return pose;
}

Selection run_select(const py::handle& x_a, const py::handle& x_b, const py::handle& K,
                     const py::object& options, const py::object& distances,
                     const py::object& noise_scales, const py::object& prior_pose,
                     const py::object& K_b) {
  const Points2 a = to_points(x_a, "x_a"), b = to_points(x_b, "x_b");
  const Eigen::Matrix3d K_e = to_intrinsics(K);
  const std::optional<Eigen::Matrix3d> K_b_e =
      K_b.is_none() ? std::nullopt : std::optional<Eigen::Matrix3d>(to_intrinsics(K_b, "K_b"));
  const Options o = to_options<Options>(options, "Options");
  MatchPriors priors;
  priors.distances = to_vector(distances, "distances");
  priors.noise_scales = to_vector(noise_scales, "noise_scales");
  priors.pose = to_pose(prior_pose);
  py::gil_scoped_release release;
  if (K_b_e) return select(a, b, K_e, *K_b_e, o, priors);
  return select(a, b, K_e, o, priors);
}

MatchResult run_match_orb(const py::handle& image_a, const py::handle& image_b,
                          const py::object& options, const py::object& mask_a,
                          const py::object& mask_b) {
  const cv::Mat a = to_image(image_a, "image_a"), b = to_image(image_b, "image_b");
  const cv::Mat ma = to_image(mask_a, "mask_a"), mb = to_image(mask_b, "mask_b");
  if (a.empty() || b.empty()) throw InvalidInput("match_orb: the images must not be empty");
  const MatchingOptions o = to_options<MatchingOptions>(options, "MatchingOptions");
  py::gil_scoped_release release;
  return match_orb(a, b, o, ma, mb);
}

FrameResult run_sequence_add(Sequence& sequence, const py::handle& frame) {
  const cv::Mat image = to_image(frame, "frame");
  if (image.empty()) throw InvalidInput("Sequence.add: the frame must not be empty");
  py::gil_scoped_release release;
  return sequence.add(image);
}

// Every option struct is validated by its own validate(); Python reads the reason.
template <typename T>
void add_validate(py::class_<T>& c) {
  c.def(
      "validate",
      [](const T& self) {
        std::string why;
        if (!self.validate(&why)) throw InvalidInput("invalid options: " + why);
      },
      "Raises InvalidInput naming the first field out of range.");
}

}  // namespace
}  // namespace python
}  // namespace mvfilter

PYBIND11_MODULE(_core, m) {
  using namespace mvfilter;          // NOLINT: the binding names every type of the library
  using namespace mvfilter::python;  // NOLINT
  m.doc() =
      "mvfilter: which feature matches between two images can be trusted for rigid "
      "two-view geometry.";
  py::register_exception<InvalidInput>(m, "InvalidInput", PyExc_ValueError);

  py::enum_<Status>(m, "Status", "The outcome of select(): a data outcome, never an exception.")
      .value("ok", Status::kOk)
      .value("too_few_matches", Status::kTooFewMatches)
      .value("degenerate", Status::kDegenerate)
      .value("no_motion", Status::kNoMotion)
      .value("estimation_failed", Status::kEstimationFailed)
      .value("pure_rotation", Status::kPureRotation)
      .value("no_structure", Status::kNoStructure);
  py::enum_<Calibration>(m, "Calibration", "Which camera model the returned geometry uses.")
      .value("given", Calibration::kGiven)
      .value("uncalibrated", Calibration::kUncalibrated)
      .value("estimated", Calibration::kEstimated);
  py::enum_<FocalMode>(m, "FocalMode", "Where the calibrated model's focal length comes from.")
      .value("given", FocalMode::kGiven)
      .value("estimate", FocalMode::kEstimate)
      .value("auto", FocalMode::kAuto);
  py::enum_<Verdict>(m, "Verdict", "Why a match was kept or dropped.")
      .value("kept", Verdict::kKept)
      .value("epipolar_outlier", Verdict::kEpipolarOutlier)
      .value("motion_vector_outlier", Verdict::kMotionVectorOutlier)
      .value("undetermined", Verdict::kUndetermined)
      .value("coherent_motion", Verdict::kCoherentMotion)
      .value("depth_outlier", Verdict::kDepthOutlier);
  py::enum_<MinimalSolver>(m, "MinimalSolver", "The minimal solver inside RANSAC.")
      .value("eight_point", MinimalSolver::kEightPoint)
      .value("five_point", MinimalSolver::kFivePoint)
      .value("seven_point", MinimalSolver::kSevenPoint);
  py::enum_<RansacScoring>(m, "RansacScoring", "MSAC cost or inlier count.")
      .value("msac", RansacScoring::kMsac)
      .value("count", RansacScoring::kCount);
  py::enum_<LambdaPolicy>(m, "LambdaPolicy", "How the motion-vector threshold is set.")
      .value("fixed", LambdaPolicy::kFixed)
      .value("pair_mean", LambdaPolicy::kPairMean)
      .value("calibrated", LambdaPolicy::kCalibrated)
      .value("noise_calibrated", LambdaPolicy::kNoiseCalibrated);
  py::enum_<RefineMethod>(m, "RefineMethod", "The refinement's cost and what moves.")
      .value("sampson", RefineMethod::kSampson)
      .value("two_view_bundle", RefineMethod::kTwoViewBundle)
      .value("pose_only", RefineMethod::kPoseOnly);

  py::class_<RansacOptions> ransac(m, "RansacOptions", "RANSAC's iteration control and seed.");
  ransac.def(py::init<>())
      .def_readwrite("confidence", &RansacOptions::confidence)
      .def_readwrite("min_iterations", &RansacOptions::min_iterations)
      .def_readwrite("max_iterations", &RansacOptions::max_iterations)
      .def_readwrite("give_up_iterations", &RansacOptions::give_up_iterations)
      .def_readwrite("give_up_inlier_ratio", &RansacOptions::give_up_inlier_ratio)
      .def_readwrite("prosac_stop_share", &RansacOptions::prosac_stop_share)
      .def_readwrite("seed", &RansacOptions::seed)
      .def_readwrite("scoring", &RansacOptions::scoring)
      .def_readwrite("final_refit", &RansacOptions::final_refit)
      .def_readwrite("final_refit_min_inlier_ratio", &RansacOptions::final_refit_min_inlier_ratio)
      .def_readwrite("refit_rounds", &RansacOptions::refit_rounds)
      .def_readwrite("local_optimization", &RansacOptions::local_optimization)
      .def_readwrite("local_optimization_points", &RansacOptions::local_optimization_points)
      .def_readwrite("local_optimization_rounds", &RansacOptions::local_optimization_rounds)
      .def_readwrite("sprt", &RansacOptions::sprt);
  add_validate(ransac);

  py::class_<EpipolarOptions> epipolar(m, "EpipolarOptions", "Stage 2: RANSAC F and epsilon.");
  epipolar.def(py::init<>())
      .def_readwrite("epsilon_px", &EpipolarOptions::epsilon_px,
                     "Sampson-distance threshold epsilon of Eq. 1, pixels")
      .def_readwrite("solver", &EpipolarOptions::solver, "the minimal solver inside RANSAC")
      .def_readwrite("ransac", &EpipolarOptions::ransac, "RANSAC's iteration control and seed")
      .def_readwrite("max_ransac_points", &EpipolarOptions::max_ransac_points,
                     "RANSAC samples and scores a seeded uniform subsample of at most this many\n"
                     "matches (0 = all); the winning model is scored on all")
      .def_readwrite("prosac", &EpipolarOptions::prosac,
                     "with distances given, sample PROSAC-style by them; False = uniform")
      .def_readwrite("motion_ranking", &EpipolarOptions::motion_ranking,
                     "without distances, the five- and seven-point solvers sample PROSAC-style by\n"
                     "how many of each match's neighbours move with it (needs prosac)")
      .def_readwrite("structureless_give_up_iterations",
                     &EpipolarOptions::structureless_give_up_iterations,
                     "with at least 250 matches, give up after this many samples when no model\n"
                     "beats chance and the matches show no local structure (status\n"
                     "no_structure); 0 = the full give-up always");
  add_validate(epipolar);

  py::class_<DegeneracyOptions> degeneracy(m, "DegeneracyOptions",
                                           "Checks before estimation and model selection.");
  degeneracy.def(py::init<>())
      .def_readwrite("no_motion_px", &DegeneracyOptions::no_motion_px)
      .def_readwrite("min_spread_px", &DegeneracyOptions::min_spread_px)
      .def_readwrite("model_selection", &DegeneracyOptions::model_selection)
      .def_readwrite("pure_rotation_share", &DegeneracyOptions::pure_rotation_share)
      .def_readwrite("planar_share", &DegeneracyOptions::planar_share)
      .def_readwrite("significance_sigmas", &DegeneracyOptions::significance_sigmas)
      .def_readwrite("hopeless_iterations", &DegeneracyOptions::hopeless_iterations)
      .def_readwrite("seed_fit_points", &DegeneracyOptions::seed_fit_points);
  add_validate(degeneracy);

  py::class_<EssentialOptions> essential(m, "EssentialOptions", "Stage 3: cheirality.");
  essential.def(py::init<>()).def_readwrite("max_depth", &EssentialOptions::max_depth);
  add_validate(essential);

  py::class_<MotionVectorOptions> mv(m, "MotionVectorOptions", "Stage 5: the motion-vector test.");
  mv.def(py::init<>())
      .def_readwrite("lambda_policy", &MotionVectorOptions::lambda_policy,
                     "how the |cos alpha| threshold is set")
      .def_readwrite("lambda_", &MotionVectorOptions::lambda,
                     "threshold on |cos alpha| for LambdaPolicy.fixed, in [0, 1]")
      .def_readwrite("calibrated_lambda", &MotionVectorOptions::calibrated_lambda,
                     "threshold for LambdaPolicy.calibrated, in [0, 1]; -1 = not calibrated")
      .def_readwrite("min_motion_px", &MotionVectorOptions::min_motion_px,
                     "a motion vector shorter than this is undetermined, pixels (>= 0)")
      .def_readwrite("min_epipole_distance_px", &MotionVectorOptions::min_epipole_distance_px,
                     "x_b this close to a finite epipole is undetermined, pixels")
      .def_readwrite("keep_undetermined", &MotionVectorOptions::keep_undetermined,
                     "keep the matches that cannot be tested")
      .def_readwrite("noise_k", &MotionVectorOptions::noise_k,
                     "LambdaPolicy.noise_calibrated: offsets beyond k sigma are outliers")
      .def_readwrite("noise_floor_px", &MotionVectorOptions::noise_floor_px,
                     "LambdaPolicy.noise_calibrated: sigma never below this, pixels")
      .def_readwrite("signed_direction", &MotionVectorOptions::signed_direction,
                     "LambdaPolicy.noise_calibrated: also reject backward motion vectors")
      .def_readwrite("rotation_uncertainty", &MotionVectorOptions::rotation_uncertainty,
                     "LambdaPolicy.noise_calibrated in select(): the refined rotation's "
                     "covariance adds to each match's noise");
  add_validate(mv);

  py::class_<RefineOptions> refine(m, "RefineOptions", "Stage 6: the refinement.");
  refine.def(py::init<>())
      .def_readwrite("enabled", &RefineOptions::enabled)
      .def_readwrite("method", &RefineOptions::method)
      .def_readwrite("huber_delta_px", &RefineOptions::huber_delta_px)
      .def_readwrite("max_iterations", &RefineOptions::max_iterations)
      .def_readwrite("function_tolerance", &RefineOptions::function_tolerance)
      .def_readwrite("max_points", &RefineOptions::max_points)
      .def_readwrite("rejection_px", &RefineOptions::rejection_px);
  add_validate(refine);

  py::class_<FocalOptions> focal(m, "FocalOptions",
                                 "A focal length from the matches: the maximum of its profile\n"
                                 "likelihood, with a Gaussian prior on ln(f / f_given).");
  focal.def(py::init<>())
      .def_readwrite("mode", &FocalOptions::mode,
                     "given; estimate (on every pair); auto (when K leaves near misses, used\n"
                     "when the matches reject K's focal length)")
      .def_readwrite("prior_sd", &FocalOptions::prior_sd, "the prior's sd of ln(f / f_given)")
      .def_readwrite("search_factor", &FocalOptions::search_factor,
                     "f is searched in [f_given / factor, f_given * factor]")
      .def_readwrite("min_evidence", &FocalOptions::min_evidence,
                     "the least drop of the negative log-likelihood that replaces K's")
      .def_readwrite("min_explained_share", &FocalOptions::min_explained_share,
                     "the least share of F's gain over K's model that the estimate must explain");
  add_validate(focal);

  py::class_<Options> options(m, "Options",
                              "The options of select(); Options() is the default mode, "
                              "Options.paper() the published method.");
  options.def(py::init<>())
      .def_readwrite("degeneracy", &Options::degeneracy, "checks before any estimation")
      .def_readwrite("epipolar", &Options::epipolar,
                     "stage 2: RANSAC F and epsilon (without RANSAC's final refit: stage 6 refits)")
      .def_readwrite("essential", &Options::essential, "stage 3: cheirality")
      .def_readwrite("motion_vector", &Options::motion_vector,
                     "stage 5: lambda policy and undetermined matches")
      .def_readwrite("refine", &Options::refine, "stage 6: the robust refinement")
      .def_readwrite("refine_rounds", &Options::refine_rounds,
                     "refine, re-score with an updated noise sigma, and repeat while more than\n"
                     "1 % of the verdicts change, at most this many times (>= 1); a later round\n"
                     "that keeps fewer than half of the matches it refined on does not count")
      .def_readwrite("use_noise_scales", &Options::use_noise_scales,
                     "use noise_scales when given: match i's noise is sigma * s_i")
      .def_readwrite("scaled_noise_share", &Options::scaled_noise_share,
                     "of a match's noise variance, the share that grows with its pyramid scale\n"
                     "s_i: its noise is sigma sqrt((1 - share) + share s_i^2); 1 = the\n"
                     "detector's model (pairs), 0 = every level alike; video_select_options()\n"
                     "sets 0.25")
      .def_readwrite("rival_share", &Options::rival_share,
                     "> 0: search for a second geometry (Selection.rival); 0 = no search")
      .def_readwrite("adaptive_epsilon", &Options::adaptive_epsilon,
                     "the final passes' gate is max(epipolar.epsilon_px, epsilon_sigmas sigma),\n"
                     "at most 4 epipolar.epsilon_px; False = a fixed gate")
      .def_readwrite("epsilon_sigmas", &Options::epsilon_sigmas,
                     "the adaptive gate in noise sigmas")
      .def_readwrite("final_epsilon_px", &Options::final_epsilon_px,
                     "the epsilon from which the gate after RANSAC starts, instead of\n"
                     "epipolar.epsilon_px; 0 = epipolar.epsilon_px (pairs);\n"
                     "video_select_options() sets 2")
      .def_readwrite("check_calibration", &Options::check_calibration,
                     "check that K fits the matches; when it does not, return the uncalibrated F\n"
                     "and judge by the epipolar test alone (Selection.calibration)")
      .def_readwrite("calibrated_share", &Options::calibrated_share,
                     "K fits when the calibrated model holds at least this share of the inliers\n"
                     "of an F fitted without K (0.95 suits rigid scenes under a nominal K)")
      .def_readwrite("label_coherent_motion", &Options::label_coherent_motion,
                     "label rejections of a spatially coherent group coherent_motion")
      .def_readwrite("depth_outlier_sigmas", &Options::depth_outlier_sigmas,
                     "a kept match whose depth along its epipolar line differs from its\n"
                     "neighbours' by more than this many deviations becomes depth_outlier;\n"
                     "0 = no such test (pairs; video_select_options() sets 4.5)")
      .def_readwrite("focal", &Options::focal,
                     "the focal length: given, or estimated from the matches (FocalOptions)")
      .def_static("paper", &Options::paper, "The paper's pipeline as published.");
  add_validate(options);

  py::class_<MatchingOptions> matching(m, "MatchingOptions",
                                       "Stage 1: ORB detection and matching.");
  matching.def(py::init<>())
      .def_readwrite("num_features", &MatchingOptions::num_features)
      .def_readwrite("scale_factor", &MatchingOptions::scale_factor)
      .def_readwrite("num_levels", &MatchingOptions::num_levels)
      .def_readwrite("fast_threshold", &MatchingOptions::fast_threshold)
      .def_readwrite("ratio", &MatchingOptions::ratio)
      .def_readwrite("cross_check", &MatchingOptions::cross_check)
      .def_readwrite("search_radius_px", &MatchingOptions::search_radius_px)
      .def_readwrite("specular_level", &MatchingOptions::specular_level,
                     "grey level from which a pixel is a glint; no keypoint is detected within "
                     "specular_margin_px of one (0 = no such test)")
      .def_readwrite("specular_margin_px", &MatchingOptions::specular_margin_px);
  add_validate(matching);

  py::class_<StageCounts>(m, "StageCounts", "How many matches each stage kept.")
      .def_readonly("matches", &StageCounts::matches, "input size N")
      .def_readonly("epipolar_inliers", &StageCounts::epipolar_inliers,
                    "stage 2: Sampson < epsilon under the RANSAC F")
      .def_readonly("in_front", &StageCounts::in_front,
                    "stage 3: epipolar inliers in front of both cameras")
      .def_readonly("motion_vector_kept", &StageCounts::motion_vector_kept,
                    "stage 5, first pass: kept by the motion-vector test")
      .def_readonly("refined_points", &StageCounts::refined_points,
                    "stage 6: matches in the refinement problem")
      .def_readonly("final_epipolar", &StageCounts::final_epipolar,
                    "final pass: Sampson < epsilon under the refined F")
      .def_readonly("kept", &StageCounts::kept,
                    "final pass: matches kept, undetermined ones included when\n"
                    "MotionVectorOptions.keep_undetermined is set")
      .def_readonly("rejected_epipolar", &StageCounts::rejected_epipolar,
                    "final verdicts epipolar_outlier")
      .def_readonly("rejected_motion_vector", &StageCounts::rejected_motion_vector,
                    "final verdicts motion_vector_outlier")
      .def_readonly("undetermined", &StageCounts::undetermined,
                    "final verdicts undetermined, kept or not (no geometry: all N)")
      .def_readonly("rejected_coherent", &StageCounts::rejected_coherent,
                    "final verdicts coherent_motion (in neither of the two rejection counts)")
      .def_readonly("rejected_depth", &StageCounts::rejected_depth,
                    "final verdicts depth_outlier (in none of the counts above)")
      .def_readonly("rejected_backward", &StageCounts::rejected_backward,
                    "motion vectors pointing backwards, among the motion-vector test's\n"
                    "rejections before any is relabelled coherent_motion");

  py::class_<RivalGeometry>(m, "RivalGeometry",
                            "A second geometry among the matches outside the epipolar gate.")
      .def_readonly("support", &RivalGeometry::support)
      .def_property_readonly("F", [](const RivalGeometry& r) { return matrix_array(r.F); })
      .def_property_readonly("R", [](const RivalGeometry& r) { return matrix_array(r.R); })
      .def_property_readonly("t", [](const RivalGeometry& r) { return matrix_array(r.t); })
      .def_property_readonly(
          "inlier_mask", [](const RivalGeometry& r) { return mask_array(r.inlier_mask); },
          "bool (N,): True = in the rival's group");

  py::class_<FocalEstimate>(m, "FocalEstimate", "What the focal-length estimate found.")
      .def_readonly("estimated", &FocalEstimate::estimated, "the profile was computed")
      .def_readonly("observable", &FocalEstimate::observable,
                    "the profile rises by more than 1/2 on both sides within the search range")
      .def_readonly("used", &FocalEstimate::used, "Selection.K holds the estimate")
      .def_readonly("focal_px", &FocalEstimate::focal_px, "the estimate of K[0, 0], pixels")
      .def_readonly("sd_log", &FocalEstimate::sd_log, "its sd in ln f (inf: unbounded)")
      .def_readonly("evidence", &FocalEstimate::evidence,
                    "L(f_given) - L(f_estimate), negative log-likelihoods")
      .def_readonly("least_quadrant_evidence", &FocalEstimate::least_quadrant_evidence,
                    "the least of the evidence's data part over the image's four quadrants")
      .def_readonly(
          "explained_share", &FocalEstimate::explained_share,
          "the share of the F without K's gain over K's model that the estimate explains");

  py::class_<Selection>(m, "Selection", "The result of select(); per-match fields have length N.")
      .def_readonly("status", &Selection::status)
      .def_readonly("calibration", &Selection::calibration,
                    "given; estimated (K with a focal length from the matches, Selection.K); or\n"
                    "uncalibrated when K did not fit the matches")
      .def_property_readonly(
          "K", [](const Selection& s) { return matrix_array(s.K); },
          "(3, 3): the K of the geometry, the given one or with the estimated focal length")
      .def_readonly("focal", &Selection::focal, "the focal-length estimate, when one was made")
      .def_property_readonly(
          "inlier_mask", [](const Selection& s) { return mask_array(s.inlier_mask); },
          "bool (N,): True = keep the match")
      .def_property_readonly(
          "verdicts",
          [](const Selection& s) {
            py::list names;
            for (Verdict v : s.verdicts) names.append(to_string(v));
            return py::module_::import("numpy").attr("array")(names, "U21");
          },
          "str (N,): kept, epipolar_outlier, motion_vector_outlier, undetermined, "
          "coherent_motion or depth_outlier")
      .def_property_readonly(
          "group_offset_px", [](const Selection& s) { return array_of(s.group_offset_px); },
          "float (N,): for coherent_motion, the group's offset (its agreeing neighbours' mean "
          "Sampson distance, signed by their side of the epipolar line), pixels; NaN elsewhere")
      .def_property_readonly(
          "sampson_px", [](const Selection& s) { return array_of(s.sampson_px); },
          "float (N,): Sampson distance to the final F, pixels")
      .def_property_readonly(
          "abs_cos_alpha", [](const Selection& s) { return array_of(s.abs_cos_alpha); },
          "float (N,): |cos alpha| of Eq. 3, NaN where not tested")
      .def_property_readonly(
          "lambda_i", [](const Selection& s) { return array_of(s.lambda_i); },
          "float (N,): the |cos| threshold applied per match, NaN where not tested")
      .def_property_readonly(
          "F", [](const Selection& s) { return matrix_array(s.F); },
          "(3, 3): x_b^T F x_a = 0, unit Frobenius norm")
      .def_property_readonly(
          "E", [](const Selection& s) { return matrix_array(s.E); }, "(3, 3): [t]x R")
      .def_property_readonly(
          "R", [](const Selection& s) { return matrix_array(s.R); }, "(3, 3): rotation b_from_a")
      .def_property_readonly(
          "t", [](const Selection& s) { return matrix_array(s.t); },
          "(3,): unit translation b_from_a")
      .def_property_readonly(
          "epipole", [](const Selection& s) { return matrix_array(s.epipole); },
          "(3,): K t, homogeneous, in image B")
      .def_property_readonly(
          "rotation_sd_deg",
          [](const Selection& s) -> py::object {
            return s.refine.has_covariance ? py::cast(s.refine.rotation_sd_deg) : py::none();
          },
          "None, or the sqrt of the largest eigenvalue of rotation_covariance, degrees")
      .def_property_readonly(
          "translation_sd_deg",
          [](const Selection& s) -> py::object {
            return s.refine.has_covariance ? py::cast(s.refine.translation_sd_deg) : py::none();
          },
          "None, or the same for translation_covariance")
      .def_property_readonly(
          "rotation_covariance",
          [](const Selection& s) -> py::object {
            return s.refine.has_covariance ? py::object(matrix_array(s.refine.rotation_covariance))
                                           : py::object(py::none());
          },
          "None, or (3, 3): the refined rotation's covariance, of w in R_true = R exp([w]x),\n"
          "radians^2, under the pair's keypoint noise (first order; without a Sampson refinement:\n"
          "None)")
      .def_property_readonly(
          "translation_covariance",
          [](const Selection& s) -> py::object {
            return s.refine.has_covariance
                       ? py::object(matrix_array(s.refine.translation_covariance))
                       : py::object(py::none());
          },
          "None, or (3, 3): the unit translation's covariance in its tangent plane, radians^2")
      .def_readonly("lambda_", &Selection::lambda, "the motion-vector threshold applied")
      .def_readonly("sigma_px", &Selection::sigma_px, "the keypoint noise sigma, pixels")
      .def_readonly("epsilon_px", &Selection::epsilon_px, "the epsilon gate applied, pixels")
      .def_readonly("refine_rounds", &Selection::refine_rounds)
      .def_property_readonly(
          "ransac_iterations", [](const Selection& s) { return s.ransac.iterations; },
          "minimal samples that the epipolar stage's RANSAC drew")
      .def_readonly("counts", &Selection::counts)
      .def_property_readonly(
          "rival",
          [](const Selection& s) -> py::object {
            return s.rival ? py::cast(*s.rival) : py::object(py::none());
          },
          "None, or the RivalGeometry found with Options.rival_share > 0")
      .def_readonly("time_ms", &Selection::time_ms, "wall time of the call in C++, ms");

  py::class_<MatchResult>(m, "MatchResult", "ORB matches of two images.")
      .def_property_readonly(
          "x_a", [](const MatchResult& r) { return points_array(r.x_a); },
          "float (N, 2): keypoints in image A, pixels")
      .def_property_readonly(
          "x_b", [](const MatchResult& r) { return points_array(r.x_b); },
          "float (N, 2): keypoints in image B, pixels")
      .def_property_readonly(
          "distances", [](const MatchResult& r) { return array_of(r.distances); },
          "float (N,): Hamming distance per match")
      .def_property_readonly(
          "noise_scales", [](const MatchResult& r) { return array_of(r.noise_scales); },
          "float (N,): keypoint noise relative to two full-resolution keypoints, from the\n"
          "keypoints' pyramid levels: sqrt((f^(2 o_a) + f^(2 o_b)) / 2)")
      .def_property_readonly(
          "octave_a", [](const MatchResult& r) { return array_of(r.octave_a); },
          "int (N,): pyramid level of the A keypoint")
      .def_property_readonly(
          "octave_b", [](const MatchResult& r) { return array_of(r.octave_b); },
          "int (N,): pyramid level of the B keypoint")
      .def_readonly("num_keypoints_a", &MatchResult::num_keypoints_a)
      .def_readonly("num_keypoints_b", &MatchResult::num_keypoints_b);

  py::class_<SequenceOptions> sequence_options(
      m, "SequenceOptions", "The sequence front end: matching, select()'s options, the window.");
  sequence_options.def(py::init<>())
      .def_readwrite("matching", &SequenceOptions::matching,
                     "ORB and the matcher; the search is a window of search_radius_px (16) around\n"
                     "each feature's position in the reference, times min(age, 4)")
      .def_readwrite("select", &SequenceOptions::select,
                     "select()'s options for every pair; video_select_options() by default")
      .def_readwrite("max_reference_age", &SequenceOptions::max_reference_age,
                     "the oldest frame a frame may be compared with, in frames back (>= 1)")
      .def_readwrite("reference_parallax_px", &SequenceOptions::reference_parallax_px,
                     "the reference is the youngest frame (ages 1, 2, 4, ...) whose matches move\n"
                     "by a median of at least this many pixels, for a baseline; 0 = the previous\n"
                     "frame first")
      .def_readwrite("min_windowed_matches", &SequenceOptions::min_windowed_matches,
                     "a windowed match that leaves fewer matches is matched again over all of\n"
                     "the reference's features")
      .def_readwrite("calibration_confirmations", &SequenceOptions::calibration_confirmations,
                     "once K has fit on this many consecutive pairs, the calibration check runs\n"
                     "on every calibration_recheck_interval-th pair only")
      .def_readwrite("calibration_recheck_interval", &SequenceOptions::calibration_recheck_interval,
                     "see calibration_confirmations; 0 = check every pair")
      .def_readwrite("warm_start", &SequenceOptions::warm_start,
                     "start each pair's RANSAC from the previous pair's pose when the pairs have\n"
                     "the same age");
  add_validate(sequence_options);
  m.def("video_select_options", &video_select_options,
        "select()'s options for a video pair: the default mode's, with the noise-calibrated\n"
        "motion-vector test at motion_vector.noise_k = 4.5 sigmas instead of 3, the depth\n"
        "test at depth_outlier_sigmas = 4.5, scaled_noise_share = 0.25 and\n"
        "final_epsilon_px = 2");

  py::class_<FrameResult>(m, "FrameResult", "One frame's result from Sequence.add().")
      .def_readonly("frame", &FrameResult::frame, "index of this frame, from 0")
      .def_property_readonly(
          "reference",
          [](const FrameResult& r) -> py::object {
            return r.reference < 0 ? py::object(py::none()) : py::object(py::int_(r.reference));
          },
          "index of the frame it was compared with; None for the first frame")
      .def_readonly("references_tried", &FrameResult::references_tried)
      .def_readonly("num_keypoints", &FrameResult::num_keypoints)
      .def_readonly("specular_pixels", &FrameResult::specular_pixels,
                    "saturated pixels of this frame (MatchingOptions.specular_level; 0 when off)")
      .def_readonly("matches", &FrameResult::matches, "A = the reference frame, B = this frame")
      .def_readonly("selection", &FrameResult::selection)
      .def_readonly("motion_vector_tested", &FrameResult::motion_vector_tested)
      .def_readonly("tracked", &FrameResult::tracked)
      .def_readonly("flipped", &FrameResult::flipped)
      .def_readonly("detect_ms", &FrameResult::detect_ms)
      .def_readonly("match_ms", &FrameResult::match_ms)
      .def_readonly("select_ms", &FrameResult::select_ms);

  py::class_<SequenceStats>(m, "SequenceStats", "Totals over the frames fed so far.")
      .def_readonly("frames", &SequenceStats::frames)
      .def_readonly("pairs", &SequenceStats::pairs)
      .def_readonly("motion_vector_pairs", &SequenceStats::motion_vector_pairs)
      .def_readonly("tracked", &SequenceStats::tracked)
      .def_readonly("flipped", &SequenceStats::flipped)
      .def("flicker", &SequenceStats::flicker,
           "flipped / tracked: the share of keypoints tracked over three frames whose verdict\n"
           "flips; NaN when nothing was tracked");

  py::class_<Sequence>(m, "Sequence",
                       "Frames fed one at a time, each detected once and compared with the\n"
                       "newest frame in a window whose pair runs the motion-vector test. Not\n"
                       "thread-safe: one Sequence per video.")
      .def(py::init([](const py::handle& K, const py::object& options, const py::object& mask) {
             const SequenceOptions o = to_options<SequenceOptions>(options, "SequenceOptions");
             return Sequence(to_intrinsics(K), o, to_image(mask, "mask"));
           }),
           py::arg("K"), py::arg("options") = py::none(), py::arg("mask") = py::none(),
           "Sequence(K, options=None, mask=None): K in the pixels of the frames fed; mask\n"
           "(uint8, the frames' size) limits detection to its non-zero pixels.")
      .def("add", &run_sequence_add, py::arg("frame"),
           "add(frame) -> FrameResult: a uint8 frame, grey (H, W) or BGR (H, W, 3), of the first\n"
           "frame's size (InvalidInput naming both sizes otherwise, the sequence unchanged).\n"
           "Releases the GIL while it runs.")
      .def_property_readonly("stats", &Sequence::stats);

  m.def("select", &run_select, py::arg("x_a"), py::arg("x_b"), py::arg("K"),
        py::arg("options") = py::none(), py::kw_only(), py::arg("distances") = py::none(),
        py::arg("noise_scales") = py::none(), py::arg("prior_pose") = py::none(),
        py::arg("K_b") = py::none(),
        "select(x_a, x_b, K, options=None, *, distances=None, noise_scales=None,\n"
        "       prior_pose=None, K_b=None) -> Selection\n\n"
        "The paper's pipeline on matched pixel coordinates: x_a, x_b are (N, 2) arrays (any real\n"
        "dtype, or lists), K a 3x3 intrinsic matrix. distances (N,) rank the matches for PROSAC\n"
        "(smaller = better); noise_scales (N,) give each match's keypoint noise relative to\n"
        "full-resolution keypoints (MatchResult.noise_scales); prior_pose (R, t), a pose expected\n"
        "near the pair's (e.g. the previous video pair's), is scored before RANSAC draws and kept\n"
        "only while no sampled model explains the matches better. K_b, when given, is image B's\n"
        "intrinsic matrix and K image A's (C++ select(x_a, x_b, K_a, K_b): F and the epipole in\n"
        "B's pixels, distances in A's). Raises InvalidInput on a\n"
        "broken contract; unlucky data is a Status. Releases the GIL while it runs.");
  m.def("match_orb", &run_match_orb, py::arg("image_a"), py::arg("image_b"),
        py::arg("options") = py::none(), py::arg("mask_a") = py::none(),
        py::arg("mask_b") = py::none(),
        "match_orb(image_a, image_b, options=None, mask_a=None, mask_b=None) -> MatchResult\n\n"
        "ORB detection on each image and ratio-test matching from A to B. Images are uint8\n"
        "arrays as cv2.imread gives them, grey (H, W) or BGR (H, W, 3); masks (same size, uint8)\n"
        "limit detection to their non-zero pixels. Releases the GIL while it runs.");
}

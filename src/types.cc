#include "mvfilter/types.h"

namespace mvfilter {

const char* to_string(Status status) {
  switch (status) {
    case Status::kOk:
      return "ok";
    case Status::kTooFewMatches:
      return "too_few_matches";
    case Status::kDegenerate:
      return "degenerate";
    case Status::kNoMotion:
      return "no_motion";
    case Status::kEstimationFailed:
      return "estimation_failed";
    case Status::kPureRotation:
      return "pure_rotation";
    case Status::kNoStructure:
      return "no_structure";
  }
  return "unknown";
}

const char* to_string(Calibration calibration) {
  switch (calibration) {
    case Calibration::kGiven:
      return "given";
    case Calibration::kUncalibrated:
      return "uncalibrated";
    case Calibration::kEstimated:
      return "estimated";
  }
  return "unknown";
}

const char* to_string(Verdict verdict) {
  switch (verdict) {
    case Verdict::kKept:
      return "kept";
    case Verdict::kEpipolarOutlier:
      return "epipolar_outlier";
    case Verdict::kMotionVectorOutlier:
      return "motion_vector_outlier";
    case Verdict::kUndetermined:
      return "undetermined";
    case Verdict::kCoherentMotion:
      return "coherent_motion";
    case Verdict::kDepthOutlier:
      return "depth_outlier";
  }
  return "unknown";
}

}  // namespace mvfilter

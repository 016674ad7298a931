# Type stub of the mvfilter module (the compiled _core and its Python wrapper).
import typing
from typing import Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = Union[npt.ArrayLike, typing.Sequence[typing.Sequence[float]]]

class InvalidInput(ValueError): ...

class Calibration:
    given: Calibration
    uncalibrated: Calibration
    estimated: Calibration
    name: str
    value: int

class FocalMode:
    given: FocalMode
    estimate: FocalMode
    auto: FocalMode
    name: str
    value: int

class Status:
    ok: Status
    too_few_matches: Status
    degenerate: Status
    no_motion: Status
    estimation_failed: Status
    pure_rotation: Status
    no_structure: Status
    name: str
    value: int

class Verdict:
    kept: Verdict
    epipolar_outlier: Verdict
    motion_vector_outlier: Verdict
    undetermined: Verdict
    coherent_motion: Verdict
    depth_outlier: Verdict
    name: str
    value: int

class MinimalSolver:
    eight_point: MinimalSolver
    five_point: MinimalSolver
    seven_point: MinimalSolver

class RansacScoring:
    msac: RansacScoring
    count: RansacScoring

class LambdaPolicy:
    fixed: LambdaPolicy
    pair_mean: LambdaPolicy
    calibrated: LambdaPolicy
    noise_calibrated: LambdaPolicy

class RefineMethod:
    sampson: RefineMethod
    two_view_bundle: RefineMethod
    pose_only: RefineMethod

class RansacOptions:
    confidence: float
    min_iterations: int
    max_iterations: int
    give_up_iterations: int
    give_up_inlier_ratio: float
    prosac_stop_share: float
    seed: int
    scoring: RansacScoring
    final_refit: bool
    final_refit_min_inlier_ratio: float
    refit_rounds: int
    local_optimization: bool
    local_optimization_points: int
    local_optimization_rounds: int
    sprt: bool
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

class EpipolarOptions:
    epsilon_px: float
    solver: MinimalSolver
    ransac: RansacOptions
    max_ransac_points: int
    prosac: bool
    motion_ranking: bool
    structureless_give_up_iterations: int
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

class DegeneracyOptions:
    no_motion_px: float
    min_spread_px: float
    model_selection: bool
    pure_rotation_share: float
    planar_share: float
    significance_sigmas: float
    hopeless_iterations: int
    seed_fit_points: int
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

class EssentialOptions:
    max_depth: float
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

class MotionVectorOptions:
    lambda_policy: LambdaPolicy
    lambda_: float
    calibrated_lambda: float
    min_motion_px: float
    min_epipole_distance_px: float
    keep_undetermined: bool
    noise_k: float
    noise_floor_px: float
    signed_direction: bool
    rotation_uncertainty: bool
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

class RefineOptions:
    enabled: bool
    method: RefineMethod
    huber_delta_px: float
    max_iterations: int
    function_tolerance: float
    max_points: int
    rejection_px: float
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

class FocalOptions:
    mode: FocalMode
    prior_sd: float
    search_factor: float
    min_evidence: float
    min_explained_share: float
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

class Options:
    degeneracy: DegeneracyOptions
    epipolar: EpipolarOptions
    essential: EssentialOptions
    motion_vector: MotionVectorOptions
    refine: RefineOptions
    refine_rounds: int
    use_noise_scales: bool
    scaled_noise_share: float
    adaptive_epsilon: bool
    epsilon_sigmas: float
    final_epsilon_px: float
    check_calibration: bool
    calibrated_share: float
    focal: FocalOptions
    rival_share: float
    label_coherent_motion: bool
    depth_outlier_sigmas: float
    def __init__(self) -> None: ...
    @staticmethod
    def paper() -> Options: ...
    def validate(self) -> None: ...

class MatchingOptions:
    num_features: int
    scale_factor: float
    num_levels: int
    fast_threshold: int
    ratio: float
    cross_check: bool
    search_radius_px: float
    specular_level: int
    specular_margin_px: float
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

class StageCounts:
    matches: int
    epipolar_inliers: int
    in_front: int
    motion_vector_kept: int
    refined_points: int
    final_epipolar: int
    kept: int
    rejected_epipolar: int
    rejected_motion_vector: int
    undetermined: int
    rejected_coherent: int
    rejected_depth: int
    rejected_backward: int

class RivalGeometry:
    support: int
    F: npt.NDArray[np.float64]
    R: npt.NDArray[np.float64]
    t: npt.NDArray[np.float64]
    inlier_mask: npt.NDArray[np.bool_]

class FocalEstimate:
    estimated: bool
    observable: bool
    used: bool
    focal_px: float
    sd_log: float
    evidence: float
    least_quadrant_evidence: float
    explained_share: float

class Selection:
    status: Status
    calibration: Calibration
    K: npt.NDArray[np.float64]
    focal: FocalEstimate
    inlier_mask: npt.NDArray[np.bool_]
    verdicts: npt.NDArray[np.str_]
    sampson_px: npt.NDArray[np.float64]
    abs_cos_alpha: npt.NDArray[np.float64]
    group_offset_px: npt.NDArray[np.float64]
    lambda_i: npt.NDArray[np.float64]
    F: npt.NDArray[np.float64]
    E: npt.NDArray[np.float64]
    R: npt.NDArray[np.float64]
    t: npt.NDArray[np.float64]
    epipole: npt.NDArray[np.float64]
    rotation_sd_deg: Optional[float]
    translation_sd_deg: Optional[float]
    rotation_covariance: Optional[npt.NDArray[np.float64]]
    translation_covariance: Optional[npt.NDArray[np.float64]]
    lambda_: float
    sigma_px: float
    epsilon_px: float
    refine_rounds: int
    ransac_iterations: int
    counts: StageCounts
    rival: Optional[RivalGeometry]
    time_ms: float

class MatchResult:
    x_a: npt.NDArray[np.float64]
    x_b: npt.NDArray[np.float64]
    distances: npt.NDArray[np.float64]
    noise_scales: npt.NDArray[np.float64]
    octave_a: npt.NDArray[np.int32]
    octave_b: npt.NDArray[np.int32]
    num_keypoints_a: int
    num_keypoints_b: int

class SequenceOptions:
    matching: MatchingOptions
    select: Options
    max_reference_age: int
    reference_parallax_px: float
    min_windowed_matches: int
    calibration_confirmations: int
    calibration_recheck_interval: int
    warm_start: bool
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

class FrameResult:
    frame: int
    reference: Optional[int]
    references_tried: int
    num_keypoints: int
    specular_pixels: int
    matches: MatchResult
    selection: Selection
    motion_vector_tested: bool
    tracked: int
    flipped: int
    detect_ms: float
    match_ms: float
    select_ms: float

class SequenceStats:
    frames: int
    pairs: int
    motion_vector_pairs: int
    tracked: int
    flipped: int
    def flicker(self) -> float: ...

class Sequence:
    def __init__(self, K: ArrayLike, options: Optional[SequenceOptions] = None,
                 mask: Optional[npt.NDArray[np.uint8]] = None) -> None: ...
    def add(self, frame: npt.NDArray[np.uint8]) -> FrameResult: ...
    @property
    def stats(self) -> SequenceStats: ...

def select(x_a: ArrayLike, x_b: ArrayLike, K: ArrayLike, options: Optional[Options] = None, *,
           distances: Optional[npt.ArrayLike] = None,
           noise_scales: Optional[npt.ArrayLike] = None,
           prior_pose: Optional[Tuple[ArrayLike, ArrayLike]] = None,
           K_b: Optional[ArrayLike] = None) -> Selection: ...
def video_select_options() -> Options: ...
def match_orb(image_a: npt.NDArray[np.uint8], image_b: npt.NDArray[np.uint8],
              options: Optional[MatchingOptions] = None,
              mask_a: Optional[npt.NDArray[np.uint8]] = None,
              mask_b: Optional[npt.NDArray[np.uint8]] = None) -> MatchResult: ...

"""mvfilter: which feature matches between two camera images can be trusted for rigid two-view
geometry (the motion-vector method for surgical video).

    import mvfilter
    s = mvfilter.select(x_a, x_b, K)            # (N, 2) pixel arrays and a 3x3 K
    keep = s.inlier_mask                        # bool (N,)
    paper = mvfilter.select(x_a, x_b, K, mvfilter.Options.paper())

Contract violations raise mvfilter.InvalidInput (a ValueError); unlucky data gives a Status.
"""

from ._core import (  # noqa: F401
    Calibration,
    DegeneracyOptions,
    EpipolarOptions,
    EssentialOptions,
    FocalEstimate,
    FocalMode,
    FocalOptions,
    InvalidInput,
    LambdaPolicy,
    MatchingOptions,
    MatchResult,
    MinimalSolver,
    MotionVectorOptions,
    Options,
    RansacOptions,
    RansacScoring,
    RefineMethod,
    RefineOptions,
    RivalGeometry,
    Selection,
    Sequence,
    SequenceOptions,
    SequenceStats,
    FrameResult,
    StageCounts,
    Status,
    Verdict,
    match_orb,
    select,
    video_select_options,
)

__all__ = [
    "Calibration", "DegeneracyOptions", "EpipolarOptions", "EssentialOptions", "FocalEstimate",
    "FocalMode", "FocalOptions", "InvalidInput", "LambdaPolicy",
    "MatchingOptions", "MatchResult", "MinimalSolver", "MotionVectorOptions", "Options",
    "RansacOptions", "RansacScoring", "RefineMethod", "RefineOptions", "RivalGeometry", "Selection",
    "Sequence", "SequenceOptions", "SequenceStats", "FrameResult", "StageCounts", "Status", "Verdict", "match_orb", "select",
    "video_select_options",
]


def _fields(obj):
    """The data fields of a bound struct, in definition order."""
    return [name for name, value in type(obj).__dict__.items()
            if isinstance(value, property) and not name.startswith("_")]


def _repr(obj):
    """ClassName(field=value, ...), nested structs included."""
    inner = ", ".join(f"{name}={getattr(obj, name)!r}" for name in _fields(obj))
    return f"{type(obj).__name__}({inner})"


def _enum_repr(value):
    return f"{type(value).__name__}.{value.name}"


for _cls in (Options, DegeneracyOptions, EpipolarOptions, RansacOptions, EssentialOptions,
             MotionVectorOptions, RefineOptions, FocalOptions, MatchingOptions, SequenceOptions,
             StageCounts, SequenceStats, FocalEstimate):
    _cls.__repr__ = _repr
for _cls in (Status, Calibration, Verdict, MinimalSolver, RansacScoring, LambdaPolicy,
             RefineMethod, FocalMode):
    _cls.__repr__ = _enum_repr
    _cls.__str__ = lambda value: value.name  # the C++ name: str(Status.ok) == "ok"


def _selection_repr(s):
    return (f"Selection(status={s.status}, matches={s.counts.matches}, kept={s.counts.kept}, "
            f"sigma_px={s.sigma_px:.3f}, time_ms={s.time_ms:.2f})")


Selection.__repr__ = _selection_repr


def _frame_repr(r):
    return (f"FrameResult(frame={r.frame}, reference={r.reference}, status={r.selection.status}, "
            f"matches={r.selection.counts.matches}, kept={r.selection.counts.kept}, "
            f"motion_vector_tested={r.motion_vector_tested})")


FrameResult.__repr__ = _frame_repr
del _cls

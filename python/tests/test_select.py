"""The binding against the C++ library: results, dtypes and shapes, contract errors, the GIL."""
import os
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import pytest

import mvfilter
from conftest import K, make_scene

# 30 % mismatches at least 5 px off their lines, 0.5 px noise: the default mode keeps nearly all
# rigid matches (its 3-sigma bound rejects about 0.3 %) and flags nearly all mismatches.
MIN_RIGID_KEPT = 0.97
MIN_MISMATCHES_FLAGGED = 0.97
MAX_ROTATION_ERROR_DEG = 0.3
PAPER_RIGID_KEPT = (0.6, 0.85)
MAX_SLIDE_DIRECTION_ERROR_DEG = 5.0


def rotation_error_deg(A, B):
    c = (np.trace(A.T @ B) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def test_keeps_the_rigid_matches_and_flags_the_mismatches(scene):
    x_a, x_b, outlier, R, _ = scene
    s = mvfilter.select(x_a, x_b, K)
    assert s.status == mvfilter.Status.ok
    assert str(s.status) == "ok"
    assert s.inlier_mask.dtype == np.bool_ and s.inlier_mask.shape == (len(x_a),)
    assert s.inlier_mask[~outlier].mean() >= MIN_RIGID_KEPT
    assert (~s.inlier_mask[outlier]).mean() >= MIN_MISMATCHES_FLAGGED
    assert rotation_error_deg(s.R, R) < MAX_ROTATION_ERROR_DEG
    assert s.F.shape == (3, 3) and s.t.shape == (3,) and s.epipole.shape == (3,)
    assert set(s.verdicts) <= {"kept", "epipolar_outlier", "motion_vector_outlier", "undetermined",
                               "coherent_motion", "depth_outlier"}
    assert (s.verdicts == "kept").sum() <= s.counts.kept  # undetermined ones may be kept too
    assert s.counts.matches == len(x_a)
    assert np.isclose(np.linalg.norm(s.t), 1.0)


def test_paper_mode_float32_and_lists(scene):
    x_a, x_b, outlier, R, _ = scene
    paper = mvfilter.select(x_a.astype(np.float32), x_b.astype(np.float32), K.astype(np.float32),
                            mvfilter.Options.paper())
    assert paper.status == mvfilter.Status.ok
    assert (~paper.inlier_mask[outlier]).mean() >= MIN_MISMATCHES_FLAGGED
    # lambda = the pair's mean |cos alpha| rejects the rigid matches below the mean: 70-72 % of
    # them are kept on seeds 1-3 (keep-all would keep 100 %).
    assert PAPER_RIGID_KEPT[0] <= paper.inlier_mask[~outlier].mean() <= PAPER_RIGID_KEPT[1]
    assert rotation_error_deg(paper.R, R) < MAX_ROTATION_ERROR_DEG
    as_lists = mvfilter.select(x_a.tolist(), x_b.tolist(), K.tolist())
    as_arrays = mvfilter.select(x_a, x_b, K)
    assert np.array_equal(as_lists.inlier_mask, as_arrays.inlier_mask)
    assert np.array_equal(as_lists.F, as_arrays.F)


def reference(x_a, x_b, K_, paper=False, distances=None, noise_scales=None):
    """The C++ select() on the same input, through a small program that reads and writes raw
    doubles."""
    n = len(x_a)
    parts = [np.array([n, 1.0 if paper else 0.0, distances is not None, noise_scales is not None],
                      float), np.asarray(K_, float).ravel(), np.asarray(x_a, float).ravel(),
             np.asarray(x_b, float).ravel()]
    parts += [np.asarray(v, float) for v in (distances, noise_scales) if v is not None]
    with tempfile.TemporaryDirectory() as d:
        inp, out = os.path.join(d, "in.bin"), os.path.join(d, "out.bin")
        np.concatenate(parts).tofile(inp)
        subprocess.run([os.environ["MVFILTER_SELECT_REFERENCE"], inp, out], check=True)
        r = np.fromfile(out, dtype=np.float64)
    head, per = r[:36], r[36:].reshape(4, n)
    return {"status": int(head[0]), "sigma_px": head[1], "lambda": head[2],
            "F": head[3:12].reshape(3, 3), "E": head[12:21].reshape(3, 3),
            "R": head[21:30].reshape(3, 3), "t": head[30:33], "epipole": head[33:36],
            "inlier_mask": per[0] != 0, "verdict": per[1].astype(int), "sampson_px": per[2],
            "abs_cos_alpha": per[3]}


def same_bits(a, b):
    return np.asarray(a, np.float64).tobytes() == np.asarray(b, np.float64).tobytes()


@pytest.mark.skipif("MVFILTER_SELECT_REFERENCE" not in os.environ,
                    reason="needs the C++ reference program (run through ctest)")
@pytest.mark.parametrize("paper", [False, True])
@pytest.mark.parametrize("priors", [False, True])
def test_bit_identical_to_the_cpp_select(paper, priors):
    x_a, x_b, _, _, _ = make_scene(n=400, seed=7)
    rng = np.random.default_rng(3)
    distances = rng.uniform(0, 64, len(x_a)) if priors else None
    scales = rng.choice([1.0, 1.2, 1.44], len(x_a)) if priors else None
    options = mvfilter.Options.paper() if paper else mvfilter.Options()
    s = mvfilter.select(x_a, x_b, K, options, distances=distances, noise_scales=scales)
    r = reference(x_a, x_b, K, paper, distances, scales)
    assert int(s.status.value) == r["status"]
    for name in ("F", "E", "R", "t", "epipole", "sampson_px", "abs_cos_alpha"):
        assert same_bits(getattr(s, name), r[name]), name
    assert same_bits(s.sigma_px, r["sigma_px"]) and same_bits(s.lambda_, r["lambda"])
    assert np.array_equal(s.inlier_mask, r["inlier_mask"])
    codes = {"kept": 0, "epipolar_outlier": 1, "motion_vector_outlier": 2, "undetermined": 3,
             "coherent_motion": 4}
    assert [codes[v] for v in s.verdicts] == list(r["verdict"])
    assert s.calibration == mvfilter.Calibration.given and str(s.calibration) == "given"
    assert s.epsilon_px >= options.epipolar.epsilon_px


def test_coherent_motion_labels_change_no_decision():
    # A group of 60 rigid matches moved 4 px across their true epipolar lines.
    x_a, x_b, _, _, _ = make_scene(n=800, seed=5)
    group = np.linalg.norm(x_a - [200.0, 200.0], axis=1) < 90.0
    x_b = x_b.copy()
    x_b[group, 1] += 4.0
    on = mvfilter.select(x_a, x_b, K)
    off_options = mvfilter.Options()
    off_options.label_coherent_motion = False
    off = mvfilter.select(x_a, x_b, K, off_options)
    assert np.array_equal(on.inlier_mask, off.inlier_mask)
    labelled = on.verdicts == "coherent_motion"
    assert labelled.sum() == on.counts.rejected_coherent > 0
    assert not (off.verdicts == "coherent_motion").any() and off.counts.rejected_coherent == 0
    assert np.all(np.isfinite(on.group_offset_px[labelled]))
    assert np.all(np.isnan(on.group_offset_px[~labelled]))
    assert not on.inlier_mask[labelled].any()


def test_contract_violations_raise_invalid_input(scene):
    x_a, x_b, _, _, _ = scene
    assert issubclass(mvfilter.InvalidInput, ValueError)
    nan = x_a.copy()
    nan[3, 1] = np.nan
    with pytest.raises(mvfilter.InvalidInput, match="match 3"):
        mvfilter.select(nan, x_b, K)
    with pytest.raises(ValueError, match="differ in size"):
        mvfilter.select(x_a[:-1], x_b, K)
    with pytest.raises(ValueError):
        mvfilter.select(x_a, x_b, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="shape"):
        mvfilter.select(x_a[:, :1], x_b[:, :1], K)
    with pytest.raises(ValueError, match="3x3"):
        mvfilter.select(x_a, x_b, np.eye(2))
    with pytest.raises(ValueError, match="distances"):
        mvfilter.select(x_a, x_b, K, distances=np.ones(5))
    with pytest.raises(ValueError):
        mvfilter.select(x_a, x_b, K, noise_scales=-np.ones(len(x_a)))
    with pytest.raises(ValueError):
        mvfilter.select("not points", x_b, K)
    bad = mvfilter.Options()
    bad.epipolar.epsilon_px = -1.0
    with pytest.raises(ValueError, match="epsilon_px"):
        mvfilter.select(x_a, x_b, K, bad)
    with pytest.raises(ValueError, match="epsilon_px"):
        bad.validate()
    share = mvfilter.Options()
    share.calibrated_share = 1.5
    with pytest.raises(ValueError, match="calibrated_share"):
        share.validate()
    give_up = mvfilter.Options()
    give_up.epipolar.structureless_give_up_iterations = -1
    with pytest.raises(ValueError, match="structureless_give_up_iterations"):
        mvfilter.select(x_a, x_b, K, give_up)


def test_a_prior_pose_stands_in_for_the_lucky_sample():
    # 70 % mismatches and RANSAC allowed one sample: the true pose as the prior carries the pair.
    x_a, x_b, outlier, R, t = make_scene(n=400, outlier_ratio=0.7, seed=3)
    one = mvfilter.Options()
    one.epipolar.ransac.min_iterations = 1
    one.epipolar.ransac.max_iterations = 1
    s = mvfilter.select(x_a, x_b, K, one, prior_pose=(R, t))
    assert s.status == mvfilter.Status.ok
    assert s.inlier_mask[~outlier].mean() >= MIN_RIGID_KEPT
    assert rotation_error_deg(s.R, R) < MAX_ROTATION_ERROR_DEG
    with pytest.raises(mvfilter.InvalidInput, match="prior pose"):
        mvfilter.select(x_a, x_b, K, prior_pose=(2 * np.eye(3), t))
    with pytest.raises(mvfilter.InvalidInput, match="prior_pose"):
        mvfilter.select(x_a, x_b, K, prior_pose=R)
    assert mvfilter.SequenceOptions().warm_start


def test_ransac_iterations_are_the_samples_drawn():
    x_a, x_b, outlier, R, t = make_scene(n=400, outlier_ratio=0.3, seed=4)
    default = mvfilter.Options()
    s = mvfilter.select(x_a, x_b, K, default)
    assert default.epipolar.ransac.min_iterations <= s.ransac_iterations
    assert s.ransac_iterations <= default.epipolar.ransac.max_iterations
    one = mvfilter.Options()
    one.epipolar.ransac.min_iterations = 1
    one.epipolar.ransac.max_iterations = 1
    assert mvfilter.select(x_a, x_b, K, one).ransac_iterations == 1


def test_a_video_pair_has_its_own_motion_vector_bound():
    video = mvfilter.video_select_options()
    assert mvfilter.SequenceOptions().select.motion_vector.noise_k == video.motion_vector.noise_k
    assert video.motion_vector.noise_k > mvfilter.Options().motion_vector.noise_k
    assert mvfilter.Options().depth_outlier_sigmas == 0  # pairs: no depth test
    assert video.depth_outlier_sigmas > 0
    assert mvfilter.SequenceOptions().select.depth_outlier_sigmas == video.depth_outlier_sigmas
    # video: a match's noise grows more slowly with its pyramid level; the gate starts at 2 px
    assert mvfilter.Options().scaled_noise_share == 1.0
    assert 0.0 < video.scaled_noise_share < 1.0
    assert mvfilter.Options().final_epsilon_px == 0.0
    assert video.final_epsilon_px > mvfilter.Options().epipolar.epsilon_px
    bad = mvfilter.Options()
    bad.depth_outlier_sigmas = -1.0
    x_a, x_b, _, _, _ = make_scene(n=100, outlier_ratio=0.0, seed=3)
    with pytest.raises(mvfilter.InvalidInput, match="depth_outlier_sigmas"):
        mvfilter.select(x_a, x_b, K, bad)
    bad = mvfilter.Options()
    bad.scaled_noise_share = 2.0
    with pytest.raises(mvfilter.InvalidInput, match="scaled_noise_share"):
        mvfilter.select(x_a, x_b, K, bad)


def test_a_second_motion_is_a_rival_when_asked_for():
    # 330 matches of one motion and 220 of its inverse (the second scene seen backwards).
    a1, b1, _, R, _ = make_scene(n=330, outlier_ratio=0.0, seed=4)
    b2, a2, _, _, _ = make_scene(n=220, outlier_ratio=0.0, seed=5)
    x_a, x_b = np.vstack([a1, a2]), np.vstack([b1, b2])
    assert mvfilter.select(x_a, x_b, K).rival is None  # off by default
    on = mvfilter.Options()
    on.rival_share = 0.6
    s = mvfilter.select(x_a, x_b, K, on)
    assert s.status == mvfilter.Status.ok
    assert rotation_error_deg(s.R, R) < MAX_ROTATION_ERROR_DEG
    assert s.rival is not None
    assert s.rival.inlier_mask.dtype == np.bool_ and s.rival.inlier_mask.shape == (550,)
    assert s.rival.inlier_mask[330:].mean() >= MIN_RIGID_KEPT
    assert not (s.rival.inlier_mask & s.inlier_mask).any()
    assert rotation_error_deg(s.rival.R, R.T) < MAX_ROTATION_ERROR_DEG
    assert s.rival.support == s.rival.inlier_mask.sum()


def test_too_few_matches_is_a_status(scene):
    x_a, x_b, _, _, _ = scene
    s = mvfilter.select(x_a[:5], x_b[:5], K)
    assert s.status == mvfilter.Status.too_few_matches
    assert str(s.status) == "too_few_matches"
    assert s.inlier_mask.shape == (5,) and not s.inlier_mask.any()


@pytest.mark.parametrize("empty", [[], np.float32([]), np.zeros((0, 2)), np.zeros((0, 2), np.int32)])
def test_no_matches_is_too_few_matches(empty):
    s = mvfilter.select(empty, empty, K)
    assert s.status == mvfilter.Status.too_few_matches
    assert s.inlier_mask.shape == (0,) and s.verdicts.shape == (0,)


@pytest.mark.parametrize("dtype", ["U8", np.complex128, np.bool_, object])
def test_coordinates_that_are_not_real_numbers_raise(scene, dtype):
    x_a, x_b, _, _, _ = scene
    with pytest.raises(mvfilter.InvalidInput, match="real numbers"):
        mvfilter.select(x_a.astype(dtype), x_b, K)
    with pytest.raises(mvfilter.InvalidInput, match="real numbers"):
        mvfilter.select(x_a, x_b, K.astype(dtype))


def test_options_of_the_wrong_type_raise_a_type_error_naming_the_class(scene):
    x_a, x_b, _, _, _ = scene
    with pytest.raises(TypeError, match="mvfilter.Options"):
        mvfilter.select(x_a, x_b, K, "paper")
    with pytest.raises(TypeError, match="mvfilter.MatchingOptions"):
        mvfilter.match_orb(np.zeros((64, 64), np.uint8), np.zeros((64, 64), np.uint8),
                           mvfilter.Options())
    with pytest.raises(TypeError, match="mvfilter.SequenceOptions"):
        mvfilter.Sequence(K, mvfilter.Options())


def test_every_option_and_count_field_has_a_docstring():
    for cls in (mvfilter.Options, mvfilter.EpipolarOptions, mvfilter.MotionVectorOptions,
                mvfilter.SequenceOptions, mvfilter.StageCounts):
        for name, value in vars(cls).items():
            if isinstance(value, property) and not name.startswith("_"):
                assert value.__doc__ and value.__doc__.strip(), f"{cls.__name__}.{name}"


def test_the_stub_declares_what_the_module_has():
    """Every class and function the stub declares is in the package, and the reverse."""
    stub = os.path.join(os.path.dirname(mvfilter.__file__), "__init__.pyi")
    with open(stub) as f:
        text = f.read()
    import re
    declared = set(re.findall(r"^(?:class|def) (\w+)", text, re.M))
    assert declared == set(mvfilter.__all__), declared ^ set(mvfilter.__all__)
    for name in declared:
        assert hasattr(mvfilter, name), name


def test_random_matches_are_a_status():
    # 400 uniformly random pairs of points: no geometry and no local structure.
    rng = np.random.default_rng(5)
    x_a = rng.uniform([0, 0], [640, 480], size=(400, 2))
    x_b = rng.uniform([0, 0], [640, 480], size=(400, 2))
    s = mvfilter.select(x_a, x_b, K)
    assert s.status == mvfilter.Status.no_structure
    assert str(s.status) == "no_structure"
    assert not s.inlier_mask.any()


def test_options_expose_every_field_and_read_well():
    o = mvfilter.Options()
    assert o.epipolar.epsilon_px == 1.5
    assert mvfilter.Options.paper().epipolar.epsilon_px == 2.0
    assert mvfilter.Options.paper().epipolar.solver == mvfilter.MinimalSolver.eight_point
    o.epipolar.ransac.seed = 5  # nested structs are references, not copies
    assert o.epipolar.ransac.seed == 5
    text = repr(o)
    for field in ("degeneracy=DegeneracyOptions(", "epsilon_px=1.5", "seed=5",
                  "lambda_policy=LambdaPolicy.noise_calibrated", "refine_rounds=3"):
        assert field in text, text


def test_select_releases_the_gil():
    """Another Python thread runs while select() works, shown by order, not by time. With a
    switch interval of an hour, CPython never takes the GIL from a running thread: another thread
    gets it only where the holder lets go of it. The worker marks itself inside select() and
    calls it, and the main thread, which waits for the GIL meanwhile, gets it while the mark is
    still set only if select() let go. Held through the call, the GIL passes on only after the
    mark is cleared. (A call of tens of milliseconds leaves the main thread ample time to wake.)"""
    x_a, x_b, _, _, _ = make_scene(n=20000, seed=2)
    rng = np.random.default_rng(4)  # five times the scene, jittered
    x_a = np.tile(x_a, (5, 1)) + rng.normal(0, 0.1, (5 * len(x_a), 2))
    x_b = np.tile(x_b, (5, 1)) + rng.normal(0, 0.1, (5 * len(x_b), 2))
    state = {"inside": False, "status": None}
    ready = threading.Event()

    def work():
        ready.set()  # wakes the main thread, which then waits for the GIL
        state["inside"] = True
        state["status"] = mvfilter.select(x_a, x_b, K).status
        state["inside"] = False

    interval = sys.getswitchinterval()
    sys.setswitchinterval(3600.0)
    try:
        worker = threading.Thread(target=work)
        worker.start()
        ready.wait()
        seen_inside = state["inside"]
        worker.join()
    finally:
        sys.setswitchinterval(interval)
    assert state["status"] == mvfilter.Status.ok
    assert seen_inside


def test_match_orb_on_images_as_cv2_reads_them():
    cv2 = pytest.importorskip("cv2")
    pair = os.path.join(os.environ.get("MVFILTER_EXAMPLES", "examples"), "data", "pair_000")
    grey_a = cv2.imread(os.path.join(pair, "a.jpg"), cv2.IMREAD_GRAYSCALE)
    colour_b = cv2.imread(os.path.join(pair, "b.jpg"))
    if grey_a is None or colour_b is None:
        pytest.skip("no example images")
    m = mvfilter.match_orb(grey_a, colour_b)
    assert m.x_a.shape == m.x_b.shape and m.x_a.shape[1] == 2 and len(m.x_a) > 100
    assert m.distances.shape == (len(m.x_a),) and m.octave_a.shape == (len(m.x_a),)
    scales = m.noise_scales
    assert scales.shape == (len(m.x_a),) and scales.min() >= 1.0
    K_pair = np.loadtxt(os.path.join(pair, "K.txt"))
    s = mvfilter.select(m.x_a, m.x_b, K_pair, distances=m.distances, noise_scales=scales)
    assert s.status == mvfilter.Status.ok
    assert s.counts.kept > 0.5 * len(m.x_a)
    with pytest.raises(ValueError, match="uint8"):
        mvfilter.match_orb(grey_a.astype(np.float32), colour_b)


def layered_frames(n):
    """n frames of two textured layers at depths 4 and 10 (the near one on the left half), the
    camera moving sideways: 12 and 5 px of parallax per frame, a rigid scene."""
    rng = np.random.default_rng(5)
    import cv2
    layers = []
    for _ in range(2):
        t = rng.uniform(0, 255, (480, 800)).astype(np.float32)
        t = cv2.GaussianBlur(t, (0, 0), 2.0)
        layers.append(cv2.normalize(t, None, 30, 220, cv2.NORM_MINMAX).astype(np.uint8))
    frames = []
    for k in range(n):
        near = layers[0][:, 12 * k:12 * k + 640]
        far = layers[1][:, 5 * k:5 * k + 640].copy()
        far[:, :320] = near[:, :320]
        frames.append(far)
    return frames


def test_sequence_feeds_frames_and_reports_references():
    frames = layered_frames(4)
    options = mvfilter.SequenceOptions()
    options.reference_parallax_px = 0.0  # the previous frame first
    seq = mvfilter.Sequence(K, options)
    results = [seq.add(f) for f in frames]
    assert results[0].reference is None and results[0].num_keypoints > 1000
    for k in range(1, 4):
        r = results[k]
        assert r.frame == k and r.reference == k - 1
        assert r.matches.x_a.shape[0] > 300
        assert r.selection.inlier_mask.shape == (r.matches.x_a.shape[0],)
        assert r.selection.status == mvfilter.Status.ok
        assert r.motion_vector_tested
        assert r.selection.counts.kept > 0.9 * r.selection.counts.matches  # a rigid scene
        # The camera slides along x without turning.
        assert rotation_error_deg(r.selection.R, np.eye(3)) < MAX_ROTATION_ERROR_DEG
        assert abs(r.selection.t[0]) > np.cos(np.radians(MAX_SLIDE_DIRECTION_ERROR_DEG))
    assert results[2].tracked > 300 and 0 <= results[2].flipped <= results[2].tracked
    stats = seq.stats
    assert (stats.frames, stats.pairs, stats.motion_vector_pairs) == (4, 3, 3)
    assert stats.flicker() == stats.flipped / stats.tracked
    assert "FrameResult(frame=1, reference=0" in repr(results[1])


def test_sequence_contract_errors():
    with pytest.raises(mvfilter.InvalidInput, match="3x3"):
        mvfilter.Sequence(np.eye(2))
    options = mvfilter.SequenceOptions()
    options.max_reference_age = 0
    with pytest.raises(mvfilter.InvalidInput, match="max_reference_age"):
        options.validate()
    with pytest.raises(mvfilter.InvalidInput, match="max_reference_age"):
        mvfilter.Sequence(K, options)
    seq = mvfilter.Sequence(K)
    with pytest.raises(mvfilter.InvalidInput, match="uint8"):
        seq.add(np.zeros((480, 640), np.float32))
    with pytest.raises(mvfilter.InvalidInput, match="empty"):
        seq.add(np.zeros((0, 640), np.uint8))
    assert seq.stats.frames == 0
    frames = layered_frames(2)
    seq.add(frames[0])
    with pytest.raises(mvfilter.InvalidInput, match="320x240 but the first frame is 640x480"):
        seq.add(np.ascontiguousarray(frames[1][::2, ::2]))
    assert seq.stats.frames == 1
    assert seq.add(frames[1]).reference == 0


def test_the_drawing_example_counts_and_draws_every_verdict(tmp_path):
    """examples/python/match_and_draw.py on a bundled rendered pair: its printed counts are the
    selection's, coherent_motion included, and the picture is written."""
    examples = os.environ.get("MVFILTER_EXAMPLES",
                              os.path.join(os.path.dirname(__file__), "..", "..", "examples"))
    pair = os.path.join(examples, "data", "pair_000")
    script = os.path.join(examples, "python", "match_and_draw.py")
    out = tmp_path / "m.png"
    ran = subprocess.run([sys.executable, script, os.path.join(pair, "a.jpg"),
                          os.path.join(pair, "b.jpg"), os.path.join(pair, "K.txt"), str(out)],
                         capture_output=True, text=True, env=dict(os.environ))
    assert ran.returncode == 0, ran.stderr
    import cv2
    a, b = cv2.imread(os.path.join(pair, "a.jpg")), cv2.imread(os.path.join(pair, "b.jpg"))
    m = mvfilter.match_orb(a, b)
    s = mvfilter.select(m.x_a, m.x_b, np.loadtxt(os.path.join(pair, "K.txt")),
                        distances=m.distances, noise_scales=m.noise_scales)
    c = s.counts
    assert c.rejected_coherent > 0  # the pair has a deforming region: the case that matters
    assert f"coherent motion {c.rejected_coherent};" in ran.stdout, ran.stdout
    assert f"kept {c.kept} " in ran.stdout, ran.stdout
    assert cv2.imread(str(out)).shape == b.shape


def test_the_readme_python_snippet_runs_as_shown(tmp_path, monkeypatch):
    """README.md's Python block, read from the README itself and run on a rendered pair (as
    a.png and b.png) with that pair's K and the conftest scene as x_a, x_b."""
    readme = os.path.join(os.path.dirname(__file__), "..", "..", "README.md")
    with open(readme) as f:
        text = f.read()
    start = text.index("```python\n") + len("```python\n")
    snippet = text[start:text.index("```", start)]
    import cv2
    examples = os.environ.get("MVFILTER_EXAMPLES",
                              os.path.join(os.path.dirname(__file__), "..", "..", "examples"))
    pair = os.path.join(examples, "data", "pair_000")
    for name in ("a", "b"):
        cv2.imwrite(str(tmp_path / f"{name}.png"), cv2.imread(os.path.join(pair, f"{name}.jpg")))
    monkeypatch.chdir(tmp_path)
    x_a, x_b, outlier, _, _ = make_scene()
    namespace = {"K": np.loadtxt(os.path.join(pair, "K.txt")), "x_a": x_a, "x_b": x_b}
    exec(compile(snippet, "README.md", "exec"), namespace)
    assert namespace["s"].status == mvfilter.Status.ok
    assert namespace["s"].counts.matches > 300
    assert namespace["p"].status == mvfilter.Status.ok


def test_sequence_skips_glints_when_asked():
    # Frames of grey levels 30-220 with white squares pasted in: the squares' pixels are glints.
    frames = layered_frames(2)
    for f in frames:
        f[100:112, 200:220] = 255
        f[300:306, 500:509] = 255
    glint = int(np.count_nonzero(frames[0] == 255))
    options = mvfilter.SequenceOptions()
    assert options.matching.specular_level == 0  # off by default
    plain = mvfilter.Sequence(K, options).add(frames[0])
    assert plain.specular_pixels == 0
    options.matching.specular_level = 250
    options.matching.specular_margin_px = 4.0
    seq = mvfilter.Sequence(K, options)
    results = [seq.add(f) for f in frames]
    assert [r.specular_pixels for r in results] == [glint, glint]
    # No matched keypoint of the second frame lies on a square or within the margin of one
    # (OpenCV masks each pyramid level at its own size: one level pixel of slack, here 1.2^5).
    x = results[1].matches.x_b
    slack = 4.0 - 1.2 ** 5
    for (y0, y1, x0, x1) in [(100, 111, 200, 219), (300, 305, 500, 508)]:
        dx = np.maximum(np.maximum(x0 - x[:, 0], x[:, 0] - x1), 0)
        dy = np.maximum(np.maximum(y0 - x[:, 1], x[:, 1] - y1), 0)
        assert np.all(np.maximum(dx, dy) > slack)
    options.matching.specular_level = 256
    with pytest.raises(mvfilter.InvalidInput, match="specular_level"):
        options.validate()


def test_select_takes_image_bs_own_intrinsics(scene):
    # B's points seen through a camera of 1.6 times the focal length and a shifted centre.
    x_a, x_b, outlier, R, _ = scene
    K_b = K.copy()
    K_b[0, 0] *= 1.6
    K_b[1, 1] *= 1.6
    K_b[0, 2] += 25.0
    M = K_b @ np.linalg.inv(K)
    x_b2 = x_b @ M[:2, :2].T + M[:2, 2]
    s = mvfilter.select(x_a, x_b2, K, K_b=K_b)
    assert s.status == mvfilter.Status.ok and str(s.calibration) == "given"
    assert s.inlier_mask[~outlier].mean() >= MIN_RIGID_KEPT
    assert (~s.inlier_mask[outlier]).mean() >= MIN_MISMATCHES_FLAGGED
    assert rotation_error_deg(s.R, R) < MAX_ROTATION_ERROR_DEG
    # F in B's own pixels: the rigid matches lie on its epipolar lines.
    h_a = np.c_[x_a, np.ones(len(x_a))][~outlier]
    h_b = np.c_[x_b2, np.ones(len(x_b2))][~outlier]
    lines = h_a @ s.F.T
    dist = np.abs(np.sum(lines * h_b, axis=1)) / np.hypot(lines[:, 0], lines[:, 1])
    assert np.median(dist) < 1.0
    assert str(mvfilter.select(x_a, x_b2, K).calibration) == "uncalibrated"
    with pytest.raises(mvfilter.InvalidInput, match="K_b must be a 3x3"):
        mvfilter.select(x_a, x_b2, K, K_b=np.eye(2))
    with pytest.raises(mvfilter.InvalidInput, match="K_b is not a valid intrinsic matrix"):
        mvfilter.select(x_a, x_b2, K, K_b=np.diag([1.0, -1.0, 1.0]))


# A focal length 0.6 of the true one: the default options estimate it from the matches and run
# the calibrated pipeline with it. Under the scene's 3 degree rotation the estimate is 3.5 % short
# (1.2 of its own sd).
MAX_FOCAL_ERROR = 0.06
MAX_FOCAL_SDS = 3.0


def test_a_wrong_focal_length_is_estimated_and_reported(scene):
    x_a, x_b, outlier, R, _ = scene
    K_wrong = K.copy()
    K_wrong[0, 0] *= 0.6
    K_wrong[1, 1] *= 0.6
    s = mvfilter.select(x_a, x_b, K_wrong)
    assert s.calibration == mvfilter.Calibration.estimated and str(s.calibration) == "estimated"
    f = s.focal
    assert f.estimated and f.observable and f.used
    error = abs(np.log(f.focal_px / K[0, 0]))
    assert error < MAX_FOCAL_ERROR and error < MAX_FOCAL_SDS * f.sd_log
    assert f.sd_log > 0 and f.evidence >= mvfilter.Options().focal.min_evidence
    assert f.least_quadrant_evidence > 0
    assert f.explained_share >= mvfilter.Options().focal.min_explained_share
    assert s.K.shape == (3, 3) and s.K[0, 0] == f.focal_px and s.K[0, 2] == K_wrong[0, 2]
    assert s.inlier_mask[~outlier].mean() >= MIN_RIGID_KEPT
    assert rotation_error_deg(s.R, R) < MAX_ROTATION_ERROR_DEG
    given = mvfilter.Options()
    given.focal.mode = mvfilter.FocalMode.given
    kept = mvfilter.select(x_a, x_b, K_wrong, given)
    assert not kept.focal.used and str(kept.calibration) != "estimated"
    assert np.array_equal(kept.K, K_wrong)
    bad = mvfilter.Options()
    bad.focal.prior_sd = 0.0
    with pytest.raises(ValueError, match="focal.prior_sd"):
        bad.validate()


# The refined rotation's error on a scene with known truth lies within a few of its predicted
# sds (the tests of refine_test.cc check the covariance's calibration over many draws).
MAX_ROTATION_ERROR_IN_SDS = 5.0


def test_the_pose_comes_with_its_uncertainty(scene):
    x_a, x_b, _, R, _ = scene
    s = mvfilter.select(x_a, x_b, K)
    assert s.status == mvfilter.Status.ok
    assert s.rotation_sd_deg > 0 and s.translation_sd_deg > 0
    for C in (s.rotation_covariance, s.translation_covariance):
        assert C.shape == (3, 3) and np.allclose(C, C.T)
        assert np.linalg.eigvalsh(C).min() > -1e-15
    assert np.isclose(np.degrees(np.sqrt(np.linalg.eigvalsh(s.rotation_covariance).max())),
                      s.rotation_sd_deg)
    assert abs(s.translation_covariance @ s.t).max() < 1e-12  # in the tangent plane of t
    assert rotation_error_deg(s.R, R) < MAX_ROTATION_ERROR_IN_SDS * s.rotation_sd_deg
    # Without a Sampson refinement there is none: too few matches, or paper mode's Eq. 5.
    assert mvfilter.select(x_a[:5], x_b[:5], K).rotation_covariance is None
    paper = mvfilter.select(x_a, x_b, K, mvfilter.Options.paper())
    assert paper.rotation_sd_deg is None and paper.translation_covariance is None

"""Two images -> mvfilter.match_orb -> mvfilter.select -> a drawing.

    python3 examples/python/match_and_draw.py A.png B.png K.txt [out.png]

K.txt holds the 3x3 intrinsic matrix. The drawing shows each match as its motion vector on image
B: kept green, epipolar rejections red, motion-vector rejections yellow, rejections of a spatially
coherent group (coherent_motion) magenta, depth rejections (depth_outlier, with
Options.depth_outlier_sigmas set) orange, undetermined grey. Every verdict select() can give is
drawn and counted.
"""
import sys

import cv2
import numpy as np

import mvfilter

COLOURS = {"kept": (0, 200, 0), "epipolar_outlier": (0, 0, 255),
           "motion_vector_outlier": (0, 220, 255), "coherent_motion": (200, 60, 200),
           "depth_outlier": (0, 140, 255), "undetermined": (160, 160, 160)}


def draw(image_b, x_a, x_b, verdicts):
    canvas = image_b.copy() if image_b.ndim == 3 else cv2.cvtColor(image_b, cv2.COLOR_GRAY2BGR)
    # Kept matches first, so that the rejections stay visible on top of them.
    unknown = set(verdicts) - set(COLOURS)
    if unknown:
        raise ValueError(f"verdicts without a colour: {sorted(unknown)}")
    for kind in ("kept", "undetermined", "coherent_motion", "depth_outlier",
                 "motion_vector_outlier", "epipolar_outlier"):
        for a, b in zip(x_a[verdicts == kind], x_b[verdicts == kind]):
            cv2.line(canvas, tuple(np.round(a).astype(int)), tuple(np.round(b).astype(int)),
                     COLOURS[kind], 1, cv2.LINE_AA)
            cv2.circle(canvas, tuple(np.round(b).astype(int)), 2, COLOURS[kind], -1)
    return canvas


def main(argv):
    if len(argv) < 4:
        print(__doc__)
        return 2
    image_a, image_b = cv2.imread(argv[1]), cv2.imread(argv[2])
    if image_a is None or image_b is None:
        print("cannot read the images", file=sys.stderr)
        return 2
    K = np.loadtxt(argv[3])
    m = mvfilter.match_orb(image_a, image_b)
    s = mvfilter.select(m.x_a, m.x_b, K, distances=m.distances,
                        noise_scales=m.noise_scales)
    c = s.counts
    print(f"{len(m.x_a)} matches, status {s.status}, kept {c.kept} "
          f"(of them undetermined {np.count_nonzero(s.inlier_mask & (s.verdicts == 'undetermined'))}), "
          f"rejected: epipolar {c.rejected_epipolar}, motion vector {c.rejected_motion_vector}, "
          f"coherent motion {c.rejected_coherent}; sigma {s.sigma_px:.2f} px, {s.time_ms:.1f} ms")
    out = argv[4] if len(argv) > 4 else "matches.png"
    cv2.imwrite(out, draw(image_b, m.x_a, m.x_b, s.verdicts))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

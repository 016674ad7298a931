"""mvfilter.select on points from another matcher (here OpenCV's SIFT with a ratio test; the same
holds for SuperPoint/LightGlue, LoFTR or any list of pixel correspondences).

    python3 examples/python/own_points.py A.png B.png K.txt

select() takes (N, 2) arrays of pixel coordinates in any real dtype; a quality per match
(`distances`, smaller = better) lets RANSAC try the best matches first.
"""
import sys

import cv2
import numpy as np

import mvfilter


def sift_matches(image_a, image_b, ratio=0.8):
    sift = cv2.SIFT_create(4000)
    kp_a, d_a = sift.detectAndCompute(image_a, None)
    kp_b, d_b = sift.detectAndCompute(image_b, None)
    if d_a is None or d_b is None:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0)
    pairs = cv2.BFMatcher(cv2.NORM_L2).knnMatch(d_a, d_b, k=2)
    good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < ratio * p[1].distance]
    x_a = np.float32([kp_a[g.queryIdx].pt for g in good])
    x_b = np.float32([kp_b[g.trainIdx].pt for g in good])
    return x_a, x_b, np.float32([g.distance for g in good])


def main(argv):
    if len(argv) < 4:
        print(__doc__)
        return 2
    image_a = cv2.imread(argv[1], cv2.IMREAD_GRAYSCALE)
    image_b = cv2.imread(argv[2], cv2.IMREAD_GRAYSCALE)
    if image_a is None or image_b is None:
        print("cannot read the images", file=sys.stderr)
        return 2
    x_a, x_b, distances = sift_matches(image_a, image_b)
    s = mvfilter.select(x_a, x_b, np.loadtxt(argv[3]), distances=distances)
    print(f"{len(x_a)} SIFT matches, status {s.status}, kept {int(s.inlier_mask.sum())}")
    if s.status == mvfilter.Status.ok:
        print("R =\n", np.round(s.R, 4), "\nt =", np.round(s.t, 4))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

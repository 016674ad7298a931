"""Synthetic two-view scenes with known truth for the binding's tests."""
import numpy as np
import pytest

K = np.array([[520.0, 0.0, 320.0], [0.0, 520.0, 240.0], [0.0, 0.0, 1.0]])


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def make_scene(n=600, outlier_ratio=0.3, noise_px=0.5, seed=1):
    """A rigid scene (depth 3-8, K of 520 px, sideways and forward motion) plus mismatches at least
    5 px off their true epipolar lines. Returns x_a, x_b, the outlier flags, R and t."""
    rng = np.random.default_rng(seed)
    R = rotation([0.2, 1.0, 0.1], np.deg2rad(3.0))
    t = np.array([0.8, 0.1, 0.2])
    t /= np.linalg.norm(t)
    x_a, x_b = [], []
    while len(x_a) < n:
        X = np.array([rng.uniform(-3, 3), rng.uniform(-2, 2), rng.uniform(3, 8)])
        Y = R @ X + t
        a = (K @ X)[:2] / X[2]
        b = (K @ Y)[:2] / Y[2]
        if Y[2] > 0.5 and 0 <= b[0] < 640 and 0 <= b[1] < 480 and 0 <= a[0] < 640 and 0 <= a[1] < 480:
            x_a.append(a)
            x_b.append(b)
    x_a = np.array(x_a) + rng.normal(0, noise_px, (n, 2))
    x_b = np.array(x_b) + rng.normal(0, noise_px, (n, 2))
    outlier = np.zeros(n, bool)
    E = np.cross(np.eye(3), t) @ R  # [t]x R, row by row
    Kinv = np.linalg.inv(K)
    F = Kinv.T @ E @ Kinv
    for i in rng.choice(n, int(outlier_ratio * n), replace=False):
        line = F @ np.append(x_a[i], 1.0)
        while True:
            b = np.array([rng.uniform(0, 640), rng.uniform(0, 480)])
            if abs(line @ np.append(b, 1.0)) / np.hypot(line[0], line[1]) >= 5.0:
                break
        x_b[i] = b
        outlier[i] = True
    return x_a, x_b, outlier, R, t


@pytest.fixture
def scene():
    return make_scene()

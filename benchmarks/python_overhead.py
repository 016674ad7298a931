"""What the Python binding adds to a select() call: the wall time of mvfilter.select() from Python
against the wall time of the C++ select() inside it (Selection.time_ms), on the same call, so the
two are always measured in the same machine state. 2000 matches, 30 % mismatches.

    PYTHONPATH=build/python /usr/bin/python3 benchmarks/python_overhead.py [CALLS]
"""
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "python", "tests"))
import mvfilter  # noqa: E402
from conftest import K, make_scene  # noqa: E402


def main(argv):
    calls = int(argv[1]) if len(argv) > 1 else 2000
    x_a, x_b, _, _, _ = make_scene(n=2000, outlier_ratio=0.3, seed=1)
    python_ms, cpp_ms = [], []
    for _ in range(20):  # warm-up
        mvfilter.select(x_a, x_b, K)
    for _ in range(calls):
        t0 = time.perf_counter()
        s = mvfilter.select(x_a, x_b, K)
        python_ms.append((time.perf_counter() - t0) * 1e3)
        cpp_ms.append(s.time_ms)
        _ = s.inlier_mask  # one result array read back, as a caller would
    python_ms, cpp_ms = np.array(python_ms), np.array(cpp_ms)
    print(f"{calls} calls, 2000 matches, 30 % mismatches")
    print(f"C++ select():           median {np.median(cpp_ms):.3f} ms")
    print(f"Python mvfilter.select: median {np.median(python_ms):.3f} ms")
    print(f"overhead: median {np.median(python_ms - cpp_ms) * 1e3:.1f} us per call, "
          f"{100 * (np.median(python_ms / cpp_ms) - 1):.1f} % (median of the per-call ratios)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

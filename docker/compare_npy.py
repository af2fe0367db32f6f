#!/usr/bin/python3
"""Compares two .npy arrays for docker/test.sh (Debian's python3 + python3-numpy).

  compare_npy.py exact EXPECTED ACTUAL          same shape, identical values
  compare_npy.py codes OFFLINE CLIENT           identical codes, both (N, 2), columns up/down, as
                                                 `bailando generate --codes-out` and
                                                 `bailando-client --codes-out` write them
                                                 (docs/motion.md, "Files"); (2, N) is refused
  compare_npy.py close EXPECTED ACTUAL REL_TOL  same shape, max |a - e| <= REL_TOL * max |e|
                                                 (joints: the reference data's agreement criterion)
Prints one line with the shapes and the largest difference. Exit 0 equal, 1 different, 2 bad use.
"""

import sys

import numpy as np


def codes_layout_problem(codes):
    """None if `codes` is (N, 2) codes, else what is wrong (naming the other layout)."""
    if codes.ndim == 2 and codes.shape[1] == 2:
        return None
    if codes.ndim == 2 and codes.shape[0] == 2:
        return (f"codes.npy is (2, N) {codes.shape}: this tool reads (N, 2), one row per code, "
                f"columns up and down (docs/motion.md, \"Files\")")
    return f"codes have shape {codes.shape}, expected (N, 2): columns up and down"


def main(argv):
    if len(argv) < 4 or argv[1] not in ("exact", "codes", "close") or (argv[1] == "close") != (len(argv) == 5):
        sys.stderr.write(__doc__)
        return 2
    mode, expected_path, actual_path = argv[1], argv[2], argv[3]
    expected = np.load(expected_path)
    actual = np.load(actual_path)
    if mode == "codes":
        for path, codes in ((expected_path, expected), (actual_path, actual)):
            problem = codes_layout_problem(codes)
            if problem is not None:
                print(f"{path}: {problem}")
                return 1
        mode = "exact"
    if expected.shape != actual.shape:
        print(f"shape differs: expected {expected.shape}, got {actual.shape}")
        return 1
    diff = np.abs(expected.astype(np.float64) - actual.astype(np.float64))
    max_diff = float(diff.max()) if diff.size else 0.0
    if mode == "exact":
        ok = bool(np.array_equal(expected, actual))
        print(f"{'identical' if ok else 'DIFFERENT'}: shape {expected.shape}, "
              f"{int(np.count_nonzero(diff))} of {diff.size} values differ")
        return 0 if ok else 1
    scale = float(np.abs(expected).max()) if expected.size else 0.0
    tolerance = float(argv[4]) * scale
    ok = bool(np.isfinite(actual).all()) and max_diff <= tolerance
    print(f"{'within tolerance' if ok else 'OUT OF TOLERANCE'}: shape {expected.shape}, "
          f"max |diff| {max_diff:.3g} (tolerance {tolerance:.3g} = {argv[4]} x max |expected| {scale:.3g})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))

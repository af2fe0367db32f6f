#!/usr/bin/python3
"""Compares two .npy arrays for docker/test.sh (Debian's python3 + python3-numpy).

  compare_npy.py exact EXPECTED ACTUAL          same shape, identical values
  compare_npy.py codes OFFLINE CLIENT           identical codes; OFFLINE as `bailando generate
                                                 --codes-out` writes them, (2, N) rows up/down,
                                                 CLIENT as `bailando-client --codes-out`, (N, 2)
  compare_npy.py close EXPECTED ACTUAL REL_TOL  same shape, max |a - e| <= REL_TOL * max |e|
                                                 (joints: the reference data's agreement criterion)
Prints one line with the shapes and the largest difference. Exit 0 equal, 1 different, 2 bad use.
"""

import sys

import numpy as np


def main(argv):
    if len(argv) < 4 or argv[1] not in ("exact", "codes", "close") or (argv[1] == "close") != (len(argv) == 5):
        sys.stderr.write(__doc__)
        return 2
    mode, expected_path, actual_path = argv[1], argv[2], argv[3]
    expected = np.load(expected_path)
    actual = np.load(actual_path)
    if mode == "codes":
        if expected.ndim != 2 or expected.shape[0] != 2:
            print(f"offline codes have shape {expected.shape}, expected (2, N)")
            return 1
        expected, mode = expected.T, "exact"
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

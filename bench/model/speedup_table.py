#!/usr/bin/env python3
"""Prints the model-core speed table from one run of scripts/bench-vs-original.sh: the original
Bailando code's figures (original.jsonl, one JSON object per thread count, from
original_baseline.py) against model_bench's (PRECISION.json, --benchmark_format=json), as a
Markdown table of milliseconds and speed-ups at each thread count.

Usage: speedup_table.py RUN_DIR PRECISION...
"""
import json
import re
import sys


def bench_figures(path):
    """{(benchmark name without the arguments, threads, B, shift15): counters}"""
    figures = {}
    for b in json.load(open(path))["benchmarks"]:
        if b.get("run_type") == "aggregate":
            continue
        name = b["name"].split("/")[0]
        args = dict(re.findall(r"(\w+):(\d+)", b["name"]))
        key = (name, int(args.get("threads", 0)), int(args.get("B", 0)), int(args.get("shift15", 0)))
        figures[key] = b
    return figures


def main():
    run_dir, precisions = sys.argv[1], sys.argv[2:]
    original = {}
    for line in open(f"{run_dir}/original.jsonl"):
        if not line.startswith("{"):  # the original code prints its own messages too
            continue
        row = json.loads(line)
        original[row["threads"]] = row
    threads = sorted(original)
    bench = {p: bench_figures(f"{run_dir}/{p}.json") for p in precisions}
    rows = [
        ("GPT step, default window (28 codes of context), ms", "default_window_ms_per_step",
         ("BM_GptStepDefaultWindow", 0, 0), "ms_per_step"),
        ("GPT step, shift 15 (mean over whole cycles), ms", "shift15_ms_per_step",
         ("BM_GptStepShift15Cycle", 0, 0), "ms_per_step"),
        ("VQ-VAE decode per code, ms", "vqvae_decode_ms_per_code",
         ("BM_VqvaeDecode", 0, 0), "ms_per_code"),
    ]
    header = "| | threads | original | " + " | ".join(
        f"{p} (speed-up)" for p in precisions) + " |"
    print(header)
    print("|---" * (3 + len(precisions)) + "|")
    for label, original_key, (name, b, shift), counter in rows:
        for t in threads:
            base = original[t][original_key]
            cells = []
            for p in precisions:
                entry = bench[p].get((name, t, b, shift))
                if entry is None:
                    cells.append("-")
                    continue
                value = entry[counter]
                cells.append(f"{value:.1f} ({base / value:.2f}x)")
            print(f"| {label} | {t} | {base:.1f} | " + " | ".join(cells) + " |")
    # Batched steps: session-steps per second of 8 sessions stepped together, against the
    # original's one stream (it has no batching): 1000 / its ms per step.
    for shift, original_key in ((0, "default_window_ms_per_step"), (1, "shift15_ms_per_step")):
        for t in threads:
            base = 1e3 / original[t][original_key]
            cells = []
            for p in precisions:
                eight = bench[p].get(("BM_BatchedStep", t, 8, shift))
                if eight is None:
                    cells.append("-")
                    continue
                rate = eight["session_steps_per_s"]
                cells.append(f"{rate:.1f} ({rate / base:.2f}x)")
            window = "shift 15" if shift else "default window"
            print(f"| 8 sessions batched, {window}, session-steps/s | {t} | {base:.1f} | " +
                  " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

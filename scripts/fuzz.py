#!/usr/bin/env python3
"""Fuzz campaigns (issue 12): random surfaces, strings and option values through both styles and
both vector writers, checking the properties of ``tests/fuzzing.py``.  Every failing case is
saved as replayable JSON in ``--out`` (default ``fuzz-failures/``).

    .venv/bin/python scripts/fuzz.py --cases 10000 --seed 1 --json campaign.json
    .venv/bin/python scripts/fuzz.py --replay fuzz-failures/case-0001.json
"""
import argparse
import collections
import importlib.util
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location("_venv", os.path.join(HERE, "_venv.py"))
_venv = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_venv)
_venv.ensure(("numpy", "fontTools", "hypothesis"))

_spec = importlib.util.spec_from_file_location("fuzzing", os.path.join(HERE, "..", "tests", "fuzzing.py"))
fuzzing = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fuzzing)


def campaign(n, seed, out_dir, report_every=500):
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as fixed_seed
    counts = collections.Counter()
    kinds = collections.Counter()
    saved = []
    t0 = time.perf_counter()

    @fixed_seed(seed)
    @settings(max_examples=n, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(fuzzing.cases())
    def one(case):
        outcome, problems = fuzzing.check_case(case)
        counts[outcome] += 1
        for p in problems:
            kinds[p.split(":")[0]] += 1
        if problems:
            os.makedirs(out_dir, exist_ok=True)
            path = os.path.join(out_dir, f"case-{len(saved) + 1:04d}.json")
            with open(path, "w") as f:
                json.dump({"problems": problems, "case": case}, f, allow_nan=True)
            saved.append(path)
        total = sum(counts.values())
        if report_every and total % report_every == 0:
            print(f"{total} cases, {dict(counts)}, {time.perf_counter() - t0:.0f} s", file=sys.stderr)

    one()
    return {"cases": sum(counts.values()), "outcomes": dict(counts), "problems": dict(kinds),
            "saved": saved, "seconds": time.perf_counter() - t0, "seed": seed}


def replay(path):
    with open(path) as f:
        data = json.load(f)
    case = data.get("case", data)
    outcome, problems = fuzzing.check_case(case)
    return {"case": path, "outcome": outcome, "problems": problems}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="fuzz-failures")
    ap.add_argument("--json", help="write the campaign summary here")
    ap.add_argument("--replay", nargs="+", help="re-run saved cases")
    a = ap.parse_args(argv)
    if a.replay:
        res = [replay(p) for p in a.replay]
        print(json.dumps(res, indent=2))
        return int(any(r["problems"] for r in res))
    res = campaign(a.cases, a.seed, a.out)
    print(json.dumps(res, indent=2))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=2)
    return int(bool(res["saved"]))


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""TextArt benchmarks: ``python scripts/bench.py SUBCOMMAND [options]`` prints JSON.

Subcommands: compose, zbuffer, text, hatch, compare, mesh, plotter, blender, frames, blender-dense
(``--help`` on each). Each lives in ``scripts/bench_<name>.py`` (``-`` as ``_``) with
``add_arguments(parser)`` and ``run(args) -> dict``. text, hatch and
compare time the whole CLI process as a child (``bench_cli.py``: wall, CPU, OS peak RSS). Times are
medians of several runs on this machine; ratios are measured in the same run.
``--out FILE`` also writes the JSON to FILE. ``all`` runs every bpy-free benchmark.
"""
import argparse
import contextlib
import importlib
import json
import os
import platform
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

import _venv  # noqa: E402

_venv.ensure()

NAMES = ("compose", "zbuffer", "text", "hatch", "compare", "mesh", "plotter", "blender", "frames",
         "blender-dense")
NEEDS_BPY = ("blender", "frames", "blender-dense")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="also write the JSON result to this file")
    sub = ap.add_subparsers(dest="cmd", required=True)
    mods = {}
    for name in NAMES:
        try:
            mod = importlib.import_module(f"bench_{name.replace('-', '_')}")
        except ImportError as exc:           # a benchmark whose module is missing is listed as such
            sp = sub.add_parser(name, help=f"(unavailable: {exc})")
            mods[name] = exc
            continue
        sp = sub.add_parser(name, help=(mod.__doc__ or name).strip().splitlines()[0])
        mod.add_arguments(sp)
        mods[name] = mod
    sub.add_parser("all", help="every benchmark that needs no Blender")
    args = ap.parse_args(argv)
    todo = [n for n in NAMES if n not in NEEDS_BPY] if args.cmd == "all" else [args.cmd]
    result = {"machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                          "platform": platform.platform()}}
    for name in todo:
        mod = mods[name]
        if isinstance(mod, Exception):
            result[name] = {"error": str(mod)}
            continue
        if args.cmd == "all":
            sp = argparse.ArgumentParser()
            mod.add_arguments(sp)
            sub_args = sp.parse_args([])
        else:
            sub_args = args
        with _stdout_to_stderr():         # Blender's C-level log lines would corrupt the JSON
            result[name] = mod.run(sub_args)
    text = json.dumps(result, indent=2, sort_keys=True)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    return 0


@contextlib.contextmanager
def _stdout_to_stderr():
    """File descriptor 1 (where Blender's C code logs "Saved: ..." and render progress) and
    ``sys.stdout`` point to standard error for the block, so standard output carries only JSON."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


if __name__ == "__main__":
    sys.exit(main())

"""Command line: ``python -m paper_repro bench sim|learn|all [--json]``."""

from __future__ import annotations

import argparse
import json
import sys


def _bench(args: argparse.Namespace) -> int:
    result: dict = {}
    text: list[str] = []
    if args.what in ("sim", "all"):
        from paper_repro.bench.sim import bench_sim, format_sim

        result["sim"] = bench_sim(num_envs=args.num_envs, nthread=args.threads)
        text.append(format_sim(result["sim"]))
    if args.what in ("learn", "all"):
        from paper_repro.bench.learn import bench_learn, format_report

        result["learn"] = bench_learn(device=args.device)
        text.append(format_report(result["learn"]))
    if args.json:
        # A single benchmark prints its own object; `all` nests them under their names.
        print(json.dumps(result[args.what] if args.what != "all" else result, indent=2))
    else:
        print("\n\n".join(text))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m paper_repro", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    bench = commands.add_parser("bench", help="speed benchmarks (ratios measured in one run)")
    bench.add_argument("what", choices=["sim", "learn", "all"])
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument("--num-envs", type=int, default=64, help="sim: parallel environments")
    bench.add_argument("--threads", type=int, default=2, help="sim: rollout threads")
    bench.add_argument("--device", default="cpu", help="learn: torch device (cpu or cuda)")
    bench.set_defaults(run=_bench)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())

"""`stgat-hrl bench soak`: the real-time graph for M minutes, episodes back to back; RSS, CPU and
cycle latency per minute, frame deadline misses (the library: ros/soak.py).

    stgat-hrl bench soak --minutes 30 --policy gat-hrl --json results/soak/soak-roundabout-gat-hrl.json \
        --png results/soak/soak-roundabout-gat-hrl.png
"""
from __future__ import annotations

import argparse

from ..config import DEFAULT_POLICY, GRAPH_POLICIES, SCENARIOS


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    p = bench_sub.add_parser("soak", help="the real-time graph for M minutes: RSS of every node, cycle latency "
                                          "percentiles and deadline misses per minute, plotted")
    p.add_argument("--minutes", type=float, required=True, help="[min] wall time the graph runs")
    p.add_argument("--scenario", default="roundabout", choices=SCENARIOS)
    p.add_argument("--policy", default=DEFAULT_POLICY, choices=GRAPH_POLICIES)
    p.add_argument("--seed-start", type=int, default=900_000)
    p.add_argument("--sample-s", type=float, default=5.0, help="[s] RSS / CPU sampling period")
    p.add_argument("--growth-from", type=int, default=5, help="RSS growth is measured from this minute to the last")
    p.add_argument("--real-time-factor", type=float, default=1.0)
    p.add_argument("--json", required=True, help="write the record here (atomically)")
    p.add_argument("--png", default="", help="plot RSS and latency per minute here")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..core.files import atomic_write_json
    from ..ros.launcher import interrupt_on_stop_signals
    from ..ros.soak import bench_soak, plot_soak

    if not args.minutes > 0:
        raise SystemExit(f"--minutes must be > 0, got {args.minutes}")
    interrupt_on_stop_signals()      # SIGTERM stops the graphs this bench started, as Ctrl-C does
    rec = bench_soak(args.scenario, args.policy, args.minutes, seed_start=args.seed_start, sample_s=args.sample_s,
                     rtf=args.real_time_factor, growth_from=args.growth_from)
    atomic_write_json(args.json, rec)
    if args.png:
        plot_soak(rec, args.png)
    s = rec["summary"]
    print(f"{s.get('minutes')} minutes, {s.get('frames')} frames, {rec.get('episodes')} episodes {rec['outcomes']}; "
          f"misses > {rec['miss_ms']:.0f} ms: {s.get('misses_over_100ms')}; p99 per minute {s.get('p99_per_minute_ms')}; "
          f"RSS growth from minute {s.get('rss_growth_from_minute')}: " +
          ", ".join(f"{n} {g['growth_pct']:+.2f} %" for n, g in sorted(s.get("rss_growth", {}).items())))
    print(f"wrote {args.json}" + (f" and {args.png}" if args.png else ""))
    return 0

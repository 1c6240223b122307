#!/usr/bin/env python3
"""What a network link costs the graph: the robot (sim + ptu_driver) and the workstation (learner + controller)
in two network namespaces joined by a veth pair shaped with ``tc ... tbf``, DDS over UDP only, beside the
same graph on one host.

    sudo python bench/bench_network.py [--rates 1gbit 100mbit 20mbit] [--image-links raw triggered_png]
                                       [--fastdds-profile config/fastdds/slow_link.xml]
                                       [--saccades 30] [--centre 5] [--json PATH]

For each link and each way the images cross it (``--image-links``, keys of
``saccade_bringup.graph.IMAGE_LINKS``: ``raw`` the 15 Hz raw stream; ``triggered`` one raw pair per
capture, asked on ``stereo/trigger``; ``triggered_png`` / ``triggered_jpeg`` the same compressed) it
prints exploration saccades/s, the capture wait per saccade (from the explore result), the median
``center_feature`` latency, how many requests centred, the stereo pairs the learner received, the
frames missing from a stream (gaps in its stamps) and the captures asked for again after a second
without their pair. Needs root (network namespaces); the namespaces are removed after each run.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from netns import Unavailable, dds_env, two_hosts

from saccade_bringup.graph import IMAGE_LINKS, Graph, NodeSpec, simulated_graph

ON_ROBOT = ("sim", "ptu_driver")


def run_once(rate: str | None, saccades: int, centre: int, domain: int, image_link: str = "raw", profile: Path | None = None) -> dict[str, object]:
    """One graph (two hosts over a ``rate`` link, or one host when ``rate`` is None) explored and centred by the demo;
    ``profile``: a Fast DDS XML profile for the two-host graph's processes (``config/fastdds/slow_link.xml``)."""
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
        out = work / "demo.json"
        demo = [
            sys.executable,
            "-m",
            "saccade_bringup.demo",
            "--no-graph",
            "--saccades",
            str(saccades),
            "--centre",
            str(centre),
            "--workdir",
            str(work),
            "--timeout",
            "90",
            "--json",
            str(out),
        ]
        if rate is None:
            env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
            with Graph(simulated_graph(work, image_link=image_link), env=env, log_dir=work / "logs"):
                proc = subprocess.run(demo, env=env, capture_output=True, text=True, timeout=1800)
        else:
            env = dds_env(env)
            if profile is not None:
                env.update(FASTRTPS_DEFAULT_PROFILES_FILE=str(profile.resolve()), RMW_FASTRTPS_PUBLICATION_MODE="ASYNCHRONOUS")
            with two_hosts(rate, tag=domain) as hosts:
                nodes = [
                    NodeSpec(s.name, s.module, s.params_file, s.overrides, s.remaps, hosts.prefix("robot" if s.name in ON_ROBOT else "workstation"))
                    for s in simulated_graph(work, image_link=image_link)
                ]
                with Graph(nodes, env=env, log_dir=work / "logs"):
                    proc = subprocess.run([*hosts.prefix("workstation"), *demo], env=env, capture_output=True, text=True, timeout=1800)
        if proc.returncode != 0 or not out.exists():
            return {"link": rate or "one host", "images": image_link, "ok": False, "error": (proc.stderr or proc.stdout)[-500:]}
        result = json.loads(out.read_text())
    capture = re.search(r"capture ([0-9.]+) s", str(result["explore_message"]))
    counts = re.search(r"in (\d+) pairs, (\d+) stream frames missing, (\d+) captures asked again", str(result["explore_message"]))
    requests = result["requests"]
    return {
        "link": rate or "one host",
        "images": image_link,
        "profile": profile.name if profile else "",
        "ok": True,
        "saccades_per_s": result["saccades_per_second"],
        "capture_s_per_saccade": float(capture.group(1)) if capture else None,
        "pairs_received": int(counts.group(1)) if counts else None,
        "stream_frames_missing": int(counts.group(2)) if counts else None,
        "captures_asked_again": int(counts.group(3)) if counts else None,
        "centre_latency_median_s": statistics.median(r["latency_s"] for r in requests) if requests else None,
        "centred": sum(r["status"] == "CENTRED" for r in requests),
        "requests": len(requests),
        "explore_message": result["explore_message"],
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rates", nargs="+", default=["1gbit", "100mbit", "20mbit"], help="tc tbf rates of the link")
    p.add_argument(
        "--image-links",
        nargs="+",
        default=["raw", "triggered_png"],
        choices=sorted(IMAGE_LINKS),
        help="how the images cross each link (the one-host baseline is always the raw stream)",
    )
    p.add_argument(
        "--fastdds-profile",
        type=Path,
        help="Fast DDS XML profile for the two-host runs (not the one-host "
        "baseline), e.g. config/fastdds/slow_link.xml: a flow controller for links slower than the images",
    )
    p.add_argument("--saccades", type=int, default=30)
    p.add_argument("--centre", type=int, default=5)
    p.add_argument("--json", type=Path, help="write the figures here")
    a = p.parse_args()
    rows = [run_once(None, a.saccades, a.centre, 60 + os.getpid() % 30, "raw")]
    for k, rate in enumerate(a.rates):
        for j, image_link in enumerate(a.image_links):
            try:
                rows.append(run_once(rate, a.saccades, a.centre, 91 + (k * len(a.image_links) + j) % 40, image_link, a.fastdds_profile))
            except Unavailable as why:
                print(f"two hosts cannot be made here: {why}", file=sys.stderr)
                return 2
            print(f"{rate} {image_link}: {rows[-1].get('saccades_per_s', 'failed')}", file=sys.stderr, flush=True)
    base = rows[0].get("saccades_per_s") if rows[0].get("ok") else None
    print(
        f"{'link':>10} {'images':>15} {'saccades/s':>11} {'vs one host':>12} {'capture s':>10} {'centre s':>9} {'centred':>8} "
        f"{'pairs':>6} {'missing':>8} {'re-asked':>9}"
    )
    for r in rows:
        if not r["ok"]:
            print(f"{r['link']:>10} {r['images']:>15}  failed: {r['error']!r}")
            continue
        ratio = f"{100 * r['saccades_per_s'] / base:.0f} %" if base else "-"
        print(
            f"{r['link']:>10} {r['images']:>15} {r['saccades_per_s']:11.2f} {ratio:>12} {r['capture_s_per_saccade'] or float('nan'):10.3f} "
            f"{r['centre_latency_median_s'] or float('nan'):9.2f} {r['centred']:>4}/{r['requests']} {r['pairs_received']!s:>6} "
            f"{r['stream_frames_missing']!s:>8} {r['captures_asked_again']!s:>9}"
        )
    if a.json is not None:
        a.json.write_text(json.dumps(rows, indent=2) + "\n")
        print(f"figures written to {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

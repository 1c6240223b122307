"""``bringup``: start the simulated graph (sim, ptu_driver, learner, controller) as separate processes.

    python -m saccade_bringup.bringup [--workdir data] [--scene lab] [--lifelong append]

Runs until Ctrl-C, SIGTERM (``kill``, systemd's stop, ``timeout``) or SIGHUP (a closed terminal), then stops
every node cleanly and exits 0; or until a node exits, then stops the others and exits 1. An error of its
own stops the nodes too; should bringup die without a goodbye (SIGKILL), each node stops by itself
(:mod:`saccade_bringup.graph`).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from rclpy.utilities import remove_ros_args

from saccade_bringup.graph import Graph, StopRequested, signals_stop, simulated_graph

__all__ = ["main", "parse_args"]


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--workdir", type=Path, default=Path("data"), help="sample set, model file, pty link and logs [data]")
    p.add_argument("--scene", default="lab", help="scene name (config/scenes) or YAML path")
    p.add_argument("--rig", default="bumblebee_ptu_d46", help="rig name (config/rigs) or YAML path")
    p.add_argument("--ptu-speed", type=float, help="PTU speed, deg/s [the rig's top speed: 60 for the PTU-D46-17.5]")
    p.add_argument("--lifelong", choices=("off", "append", "replace"), default="off", help="controller's life-long mode")
    return p.parse_args(remove_ros_args(list(sys.argv if argv is None else ["bringup", *argv]))[1:])


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    workdir = args.workdir.absolute()
    workdir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    # the simulated graph is for this machine: no discovery beyond it unless the user asked for it
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    graph = Graph(simulated_graph(workdir, scene=args.scene, rig=args.rig, ptu_speed_deg_s=args.ptu_speed,
                                  lifelong_mode=args.lifelong), env=env, log_dir=workdir / "logs")  # fmt: skip
    with signals_stop():
        try:
            graph.start()
            print(f"bringup: {', '.join(n.name for n in graph.nodes)} running; logs in {workdir / 'logs'}; Ctrl-C stops them",
                  flush=True)  # fmt: skip
            while not graph.failed():
                time.sleep(0.5)
            print(f"bringup: a node exited: {graph.failed()}; stopping the others", file=sys.stderr, flush=True)
            return 1
        except StopRequested as stop:
            print(f"bringup: {stop}; stopping the nodes", flush=True)
            return 0
        finally:
            statuses = graph.stop()
            print(f"bringup: stopped ({statuses})", flush=True)


if __name__ == "__main__":
    raise SystemExit(main())

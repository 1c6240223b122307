"""``bringup``: start the simulated graph (sim, ptu_driver, learner, controller) as separate processes.

    python -m saccade_bringup.bringup [--namespace head1] [--workdir data/head1] [--scene lab] [--lifelong append]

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

from saccade_bringup.graph import Graph, default_workdir, simulated_graph
from saccade_bringup.stopping import StopRequested, signals_stop

__all__ = ["main", "parse_args"]


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--namespace", default="", help="ROS namespace of the nodes and their topics, e.g. head1 [the root]")
    p.add_argument("--workdir", type=Path, help="sample set, model file, pty link and logs [data/<namespace>, data in the root]")
    p.add_argument("--scene", default="lab", help="scene name (config/scenes) or YAML path")
    p.add_argument("--rig", default="bumblebee_ptu_d46", help="rig name (config/rigs) or YAML path")
    p.add_argument("--ptu-speed", type=float, help="PTU speed, deg/s [the rig's top speed: 60 for the PTU-D46-17.5]")
    p.add_argument("--lifelong", choices=("off", "append", "replace"), default="off", help="controller's life-long mode")
    p.add_argument("--params-file", type=Path, help="a parameter file given to every node last (its /**/<node>: sections win)")
    return p.parse_args(remove_ros_args(list(sys.argv if argv is None else ["bringup", *argv]))[1:])


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        workdir = (args.workdir or default_workdir(args.namespace)).absolute()
    except ValueError as error:  # not a ROS namespace
        print(f"bringup: {error}", file=sys.stderr)
        return 2
    workdir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    # the simulated graph is for this machine: no discovery beyond it unless the user asked for it
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    user = None if args.params_file is None else args.params_file.absolute()
    graph = Graph(
        simulated_graph(
            workdir,
            scene=args.scene,
            rig=args.rig,
            ptu_speed_deg_s=args.ptu_speed,
            lifelong_mode=args.lifelong,
            namespace=args.namespace,
            user_params_file=user,
        ),
        env=env,
        log_dir=workdir / "logs",
    )
    with signals_stop():
        try:
            graph.start()
            print(f"bringup: {', '.join(n.name for n in graph.nodes)} running; logs in {workdir / 'logs'}; Ctrl-C stops them", flush=True)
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

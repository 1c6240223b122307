"""``demo``: the simulated head end to end over real DDS: explore, train, centre random features.

    python -m saccade_bringup.demo [--saccades 300] [--centre 20] [--workdir data] [--namespace head1]

Starts the graph (sim, ptu_driver, learner, controller) as separate processes, sends the
``learner/explore`` action, calls ``learner/train``, then, from the home state (0, 0),
``controller/center_feature`` with ``random_feature`` for each trial, prints the achieved centring errors and where the model and the
saccade log (the sample set) were written, and stops the graph. ``--no-graph`` talks to a graph
that is already running (e.g. started with ``bringup`` or a launch file); ``--namespace`` names the
head's namespace (the graph it starts runs there, and the demo's own node talks to it there). Ctrl-C,
SIGTERM or SIGHUP stop the graph it started and end it with exit status 128 + the signal's number; so
does an error.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections.abc import Sequence
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import rclpy
from rclpy.action import ActionClient
from rclpy.client import Client
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import JointState
from tqdm import tqdm

from saccade_bringup.graph import Graph, default_workdir, normalise_namespace, simulated_graph
from saccade_bringup.stopping import StopRequested, signals_stop
from saccade_core.validation import integer
from saccade_interfaces.action import Explore
from saccade_interfaces.srv import CenterFeature, Train
from saccade_ros.joint_states_ros import joint_state_command
from saccade_ros.messages import saccade_states_deg
from saccade_ros.requests_ros import Requests

__all__ = ["main", "parse_args", "run"]


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--saccades", type=int, default=300, help="exploratory saccades [300]")
    p.add_argument("--centre", type=int, default=20, help="random features to centre [20]")
    p.add_argument("--workdir", type=Path, help="sample set, model, logs [data/<namespace>, data in the root]")
    p.add_argument("--namespace", default="", help="the head's ROS namespace, e.g. head1 [the root]")
    p.add_argument("--scene", default="lab")
    p.add_argument("--prototypes", type=int, default=16000, help="K for learner/train [16000]")
    p.add_argument("--fresh", action="store_true", help="start a new sample set instead of resuming the one in --workdir")
    p.add_argument("--no-graph", action="store_true", help="use a graph that is already running")
    p.add_argument("--timeout", type=float, default=120.0, help="longest wait for the graph to come up, s")
    p.add_argument("--json", type=Path, help="write the outcome (exploration rate, every request) here")
    args = p.parse_args(remove_ros_args(["demo", *(sys.argv[1:] if argv is None else argv)])[1:])
    for flag, value in (("--saccades", args.saccades), ("--centre", args.centre)):
        try:
            integer(flag, value, minimum=0)
        except ValueError as error:
            p.error(str(error))
    return args


class _Home:
    """Sends the head to (0, 0) on ``ptu/cmd`` and waits until ``joint_states`` rest there."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self._cmd = node.create_publisher(JointState, "ptu/cmd", 1)
        self._states: list[JointState] = []
        node.create_subscription(JointState, "joint_states", self._states.append, 10)

    def go(self, timeout: float = 20.0) -> None:
        self._cmd.publish(joint_state_command(0.0, 0.0))
        self._states.clear()
        deadline, home_since = time.monotonic() + timeout, None
        while time.monotonic() < deadline:
            rclpy.spin_once(self._node, timeout_sec=0.05)
            at_home = bool(self._states) and max(abs(v) for v in self._states[-1].position) < 1e-3
            home_since = (home_since or time.monotonic()) if at_home else None
            if home_since is not None and time.monotonic() - home_since > 0.2:
                return
        raise TimeoutError(f"the head did not return to (0, 0) within {timeout:.0f} s")


def run(node: Node, args: argparse.Namespace, graph: Graph | None = None) -> dict[str, Any]:
    """Explore, train and centre through the graph's action and services; returns the outcome.

    Each centring trial starts with the head at home (0, 0), as in the paper's evaluation, so that a
    trial does not inherit a state near the unit's limits from the exploration or the trial before.
    """
    home = _Home(node)
    ask = Requests(node)  # a request lost to a restarting server is sent again (saccade_ros.requests_ros)
    explore = ActionClient(node, Explore, "learner/explore")
    train = node.create_client(Train, "learner/train")
    centre = node.create_client(CenterFeature, "controller/center_feature")

    def up() -> bool:
        if graph is not None and graph.failed():
            raise RuntimeError(f"a node exited while starting: {graph.failed()} (see {args.workdir / 'logs'})")
        return bool(explore.server_is_ready() and train.service_is_ready() and centre.service_is_ready())

    ask.wait_for(up, args.timeout, "learner/explore, learner/train and controller/center_feature")
    out = _explore(ask, explore, args.saccades)
    trained = ask.call(train, Train.Request(prototypes=args.prototypes), timeout=600)
    out["trained_monotonic"] = time.monotonic()
    print(f"trained: {trained.message}", flush=True)
    if not trained.success:
        raise RuntimeError(f"training failed: {trained.message}")
    requests = []
    for i in range(args.centre):
        home.go()
        requests.append(_centre_random(ask, centre))
        r = requests[-1]
        print(
            f"centre {i + 1:2d}/{args.centre}: {r['status']:11s} {r['error_px']:6.2f} px = {r['error_deg']:5.3f} deg after "
            f"{r['saccades']} saccade{'s' if r['saccades'] != 1 else ''} ({r['latency_s']:.2f} s): {r['message']}",
            flush=True,
        )
    out.update(model=trained.model_path, requests=requests, train=trained.message)
    return out


def _explore(ask: Requests, explore: ActionClient, saccades: int) -> dict[str, Any]:
    """One explore goal of ``saccades``, its progress on a bar; its outcome (raises when it failed)."""
    t0 = time.monotonic()
    out: dict[str, Any] = {"explore_started_monotonic": t0}
    with tqdm(total=saccades, desc="explore", unit="saccade") as bar:

        def feedback(msg: Any) -> None:
            bar.n = msg.feedback.saccades_done
            bar.set_postfix(vectors=msg.feedback.samples)
            bar.refresh()

        handle = ask.send_goal(explore, Explore.Goal(saccades=saccades), feedback_callback=feedback)
        if not handle.accepted:
            raise RuntimeError("learner/explore refused the goal")
        result = ask.result(handle, timeout=60 + 30 * saccades).result
    out["explore_seconds"] = time.monotonic() - t0
    out["saccades_per_second"] = result.saccades_done / max(out["explore_seconds"], 1e-9)
    out["explore_message"] = result.message
    out["dataset"] = result.dataset
    print(f"explored {result.saccades_done} saccades in {out['explore_seconds']:.0f} s ({out['saccades_per_second']:.2f}/s): {result.message}", flush=True)
    if not result.success:
        raise RuntimeError(result.message)
    return out


_STATUS_NAMES = {v: k[len("STATUS_") :] for k, v in vars(CenterFeature.Response).items() if k.startswith("STATUS_")}


def _centre_random(ask: Requests, centre: Client) -> dict[str, Any]:
    """One ``random_feature`` centring request: its answer and timing as the outcome's record."""
    t1 = time.monotonic()
    res = ask.call(centre, CenterFeature.Request(random_feature=True), timeout=120)
    latency = time.monotonic() - t1
    return {
        "status": _STATUS_NAMES.get(res.status, str(res.status)),
        "success": res.success,
        "error_px": res.achieved_error,
        "error_deg": res.achieved_error_deg,
        "saccades": len(res.saccades),
        "latency_s": latency,
        "done_monotonic": time.monotonic(),
        "message": res.message,
        "steps": [
            {
                "start_deg": saccade_states_deg(m)[0],
                "target_deg": saccade_states_deg(m)[1],
                "search_s": m.search_s,
                "move_s": m.move_s,
                "capture_s": m.capture_s,
                "detect_s": m.detect_s,
            }
            for m in res.saccades
        ],
    }


def summary(requests: list[dict[str, Any]], success_deg: float = 0.6) -> str:
    """What the requests achieved, counted over all of them (lost and diverged included)."""
    n = len(requests)
    if n == 0:
        return "no centring requests"
    degrees = [r["error_deg"] for r in requests]
    within = sum(1 for r, d in zip(requests, degrees) if r["success"] and math.isfinite(d) and d <= success_deg)
    fine = sum(1 for r, d in zip(requests, degrees) if r["success"] and math.isfinite(d) and d <= 0.2)
    finite = [d for d in degrees if math.isfinite(d)]
    px = [r["error_px"] for r in requests if math.isfinite(r["error_px"])]
    counts = {s: sum(1 for r in requests if r["status"] == s) for s in sorted({r["status"] for r in requests})}
    return (
        f"{within} of {n} random features centred within {success_deg:.2f} deg ({fine} within 0.20 deg), "
        f"re-detected by the controller; final error median {statistics.median(px) if px else float('nan'):.2f} px = "
        f"{statistics.median(finite) if finite else float('nan'):.3f} deg; saccades per request mean "
        f"{statistics.fmean(r['saccades'] for r in requests):.2f}, max {max(r['saccades'] for r in requests)}; "
        f"outcomes {counts}; median latency {statistics.median(r['latency_s'] for r in requests):.2f} s"
    )


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        namespace = normalise_namespace(args.namespace)
    except ValueError as error:
        print(f"demo: {error}", file=sys.stderr)
        return 2
    workdir = args.workdir = (args.workdir or default_workdir(namespace)).absolute()
    workdir.mkdir(parents=True, exist_ok=True)
    if args.fresh:
        for name in ("explore.samples", "forward.model"):
            (workdir / name).unlink(missing_ok=True)
    graph = nullcontext() if args.no_graph else Graph(simulated_graph(workdir, scene=args.scene, namespace=namespace), log_dir=workdir / "logs")
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)  # signals_stop stops the demo and its graph
    node = rclpy.create_node("saccade_demo", namespace=namespace or "/")
    try:
        with signals_stop(), graph:
            if not args.no_graph:
                print(f"graph: sim, ptu_driver, learner, controller started (logs: {workdir / 'logs'})", flush=True)
            out = run(node, args, None if args.no_graph else graph)  # type: ignore[arg-type]
    except (TimeoutError, RuntimeError) as error:
        print(f"demo: {error}", file=sys.stderr)
        return 1
    except StopRequested as stop:
        print(f"demo: {stop}; the graph is stopped", file=sys.stderr)
        return 128 + stop.signum
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2, default=str) + "\n")
    print("\n" + summary(out["requests"]))
    print(f"model: {out['model']}\nsaccade log (sample set): {out['dataset']}\nnode logs: {workdir / 'logs'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

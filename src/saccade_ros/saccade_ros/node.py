"""Running a node process: the one ``main`` of every node, and a clean stop on SIGINT, SIGTERM or SIGHUP.

A terminal's Ctrl-C reaches the whole process group, so under ``ros2 launch`` a node gets SIGINT
twice (the terminal's and launch's), then SIGTERM if it is slow. rclpy's own handler turns the first
into a ``KeyboardInterrupt`` wherever the main thread happens to be, shuts the context down under
threads still publishing ("publisher's context is invalid"), and the second signal interrupts the
clean-up with a traceback. :class:`StopSignals` instead turns the first SIGINT, SIGTERM or SIGHUP (a
closed terminal) into a request to stop (an event the spin loop polls) and ignores the rest; the
node's ``close()`` then stops its own threads before the context goes, and the process exits 0.

A node that dies without a goodbye (SIGKILL, a crash) stays "ready" for its peers until its DDS lease
runs out: 20 s by Fast DDS's default, and a request a client sends to that ghost is lost. Unless the
user names a Fast DDS profile (``FASTRTPS_DEFAULT_PROFILES_FILE`` / ``FASTDDS_DEFAULT_PROFILES_FILE``),
:func:`init_ros` loads :data:`PARTICIPANT_PROFILE`: a 4 s lease, announced every second.

And unless ``FASTDDS_BUILTIN_TRANSPORTS`` says otherwise, a node talks UDP only, also on one host: with
Fast DDS's shared memory, a subscriber SIGKILLed (or crashed) in the middle of a 300 kB image stalls
the publisher for good: every other subscriber, and the restarted one, gets no image again (measured:
the sim's 15 Hz stream to everyone at 0/s from 1 s after a learner's SIGKILL until the sim restarts;
eProsima/Fast-DDS#5469, open for Fast DDS 2.14). ``FASTDDS_BUILTIN_TRANSPORTS=DEFAULT`` brings shared
memory back.

Every ``TRIM_PERIOD_S`` the spinning node hands its free heap pages back to the system
(:func:`release_free_memory`, glibc's ``malloc_trim``), and soon after a node says that a burst of large
temporaries is over (:func:`release_memory_soon`: a centring request's SIFT of the whole pair, some 60 MB
a request kept in the arenas of OpenCV's threads until the next trim; a training's K-means and trees).
Each time it also unmaps the pages of numba's compiler it holds (:func:`release_library_pages`: LLVM's code,
some 70 MB, is needed only while a model's code is compiled or loaded from numba's cache; the pages stay in
the system's page cache, shared, and come back from there when the next compilation needs them). glibc gives a thread that finds its malloc
arena locked a new one (up to 8 per core, each a 64 MB heap), and the free pages of an arena stay
resident: a node's memory then steps up by tens of MB at a random moment, hours in (measured in the
soak: the controller flat at 510-515 MB for 7 minutes of centring, then +55 MB at once, and flat
again). Capping the arenas instead (``MALLOC_ARENA_MAX=2``) cost speed in ``bench_graph.py``: centring's
SIFT and re-detection took 0.29 and 0.37 s per saccade (two runs) against 0.26 s uncapped.
"""

from __future__ import annotations

import ctypes
import difflib
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from importlib.resources import files
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any
from xml.etree import ElementTree

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

__all__ = [
    "TRIM_PERIOD_S",
    "PARENT_VARIABLE",
    "PARTICIPANT_PROFILE",
    "QueuedTaskAwareExecutor",
    "StopSignals",
    "init_ros",
    "lease_duration_s",
    "malloc_thread_heaps",
    "COMPILER_LIBRARIES",
    "release_free_memory",
    "release_library_pages",
    "release_memory_soon",
    "spin_node",
    "stop_with_parent",
]

PARTICIPANT_PROFILE = Path(str(files("saccade_ros") / "data" / "fastdds_participant.xml"))
"""The Fast DDS profile of every node: a 4 s lease (a dead node is forgotten 4 s after its last announcement)."""
_PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
FAST_DDS_DEFAULT_LEASE_S = 20.0
"""Fast DDS's lease where no profile sets one."""

_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)  # Ctrl-C; kill, systemd, ros2 launch; a closed terminal

PARENT_VARIABLE = "SACCADE_STOP_WITH_PARENT"
"""Environment variable naming a node's parent process id (``saccade_bringup.graph.Graph`` sets it): the node asks the
kernel for a SIGTERM when that parent ends (``PR_SET_PDEATHSIG``), however it ends, and so stops with it."""
_PR_SET_PDEATHSIG = 1

TRIM_PERIOD_S = 30.0
"""How often a spinning node hands its free heap pages back to the system (:func:`release_free_memory`)."""
_HEAP_BYTES = 64 << 20  # glibc's HEAP_MAX_SIZE on 64-bit: a thread arena's heap is one aligned 64 MB reservation
COMPILER_LIBRARIES = ("libllvmlite",)
"""Shared libraries a node needs only at times: numba's LLVM, while compiling (:func:`release_library_pages`)."""
_MADV_DONTNEED = 4
_SOON: list[float] = [math.inf]  # when the spinning loop is asked to release free memory next (monotonic s)


class StopSignals:
    """Within ``with StopSignals() as stop``: the first SIGINT, SIGTERM or SIGHUP sets ``stop`` (a request to stop),
    later ones are ignored, until the process ends (the clean-up after the loop is never interrupted)."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signal: int | None = None

    def _handle(self, number: int, frame: FrameType | None) -> None:
        if not self.event.is_set():
            self.signal = number
            self.event.set()

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for number in _SIGNALS:
                signal.signal(number, self._handle)
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None) -> None:
        if threading.current_thread() is threading.main_thread():
            for number in _SIGNALS:
                signal.signal(number, signal.SIG_IGN)  # stopping: a second Ctrl-C must not interrupt the clean-up

    def is_set(self) -> bool:
        """Whether a stop was requested."""
        return self.event.is_set()


def release_free_memory() -> bool:
    """glibc's ``malloc_trim(0)``: hand the free pages of every malloc arena back to the system (the first call after a
    burst of large temporaries takes tens of ms, later ones well under one); ``False`` where the C library is not glibc."""
    trim = getattr(ctypes.CDLL(None), "malloc_trim", None)
    return bool(trim(ctypes.c_size_t(0))) if trim is not None else False


def release_library_pages(names: Sequence[str] = COMPILER_LIBRARIES) -> int:
    """Unmap this process's pages of the shared libraries whose path holds one of ``names``: ``madvise(MADV_DONTNEED)``
    on each of their read-only mappings that holds no page of its own (a relocated one does: it is left alone), so
    the pages leave the resident set and stay in the page cache, shared, until the library is used again. Returns
    the kB unmapped (0 where ``/proc/self/smaps`` or ``madvise`` is missing)."""
    try:
        text = Path("/proc/self/smaps").read_text()
        madvise = ctypes.CDLL(None, use_errno=True).madvise
    except (OSError, AttributeError):
        return 0
    madvise.argtypes = (ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int)
    released, current = 0, None
    for line in text.splitlines():
        fields = line.split()
        if len(fields) >= 5 and "-" in fields[0] and ":" not in fields[0]:  # a mapping's header line
            wanted = len(fields) >= 6 and any(n in fields[5] for n in names) and "w" not in fields[1]
            start, end = (int(x, 16) for x in fields[0].split("-"))
            current = [start, end, 0, 0] if wanted else None  # start, end, Rss kB, Private_Dirty kB
        elif current is not None and fields[0] in ("Rss:", "Private_Dirty:"):
            current[2 if fields[0] == "Rss:" else 3] = int(fields[1])
            if fields[0] == "Private_Dirty:" and current[3] == 0 and current[2] > 0:
                if madvise(current[0], current[1] - current[0], _MADV_DONTNEED) == 0:
                    released += current[2]
                current = None
    return released


def release_memory_soon(delay_s: float = 0.5) -> None:
    """Ask the spinning node (:func:`spin_node`) to :func:`release_free_memory` ``delay_s`` from now: once a request's
    large temporaries are freed and its answer is on its way (a trim while a thread allocates only delays it)."""
    _SOON[0] = min(_SOON[0], time.monotonic() + float(delay_s))


def malloc_thread_heaps(pid: int | str = "self") -> int:
    """How many glibc thread-arena heaps a process has mapped (anonymous ``rw-p`` + ``---p`` pairs at 64 MB boundaries)."""
    rows = []
    for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
        fields = line.split()
        if len(fields) == 5:  # anonymous: no path
            start, end = (int(x, 16) for x in fields[0].split("-"))
            rows.append((start, end, fields[1]))
    heaps = 0
    for (start, end, perms), following in zip(rows, rows[1:] + [(0, 0, "")], strict=True):
        if start % _HEAP_BYTES or perms != "rw-p":
            continue
        if end - start == _HEAP_BYTES or (following[0] == end and following[2] == "---p" and following[1] - start == _HEAP_BYTES):
            heaps += 1
    return heaps


def lease_duration_s() -> float:
    """The DDS lease of this process's participants, in s: the ``leaseDuration`` of the default participant profile of
    the Fast DDS profile file in effect (:data:`PARTICIPANT_PROFILE` unless the environment names another; read as
    :func:`init_ros` leaves it), else :data:`FAST_DDS_DEFAULT_LEASE_S`."""
    named = next((os.environ[n] for n in _PROFILE_VARIABLES if os.environ.get(n)), "")
    path = Path(named) if named else PARTICIPANT_PROFILE
    try:
        root = ElementTree.parse(path).getroot()
    except (OSError, ElementTree.ParseError):
        return FAST_DDS_DEFAULT_LEASE_S
    local = {element: element.tag.rsplit("}", 1)[-1] for element in root.iter()}
    for participant in (e for e, tag in local.items() if tag == "participant" and e.get("is_default_profile") == "true"):
        for lease in (e for e in participant.iter() if local.get(e) == "leaseDuration"):
            parts = {local.get(e): (e.text or "").strip() for e in lease}
            try:
                seconds = float(parts.get("sec", "0") or 0) + float(parts.get("nanosec", "0") or 0) * 1e-9
            except ValueError:  # DURATION_INFINITY and the like
                return FAST_DDS_DEFAULT_LEASE_S
            return seconds if seconds > 0 else FAST_DDS_DEFAULT_LEASE_S
    return FAST_DDS_DEFAULT_LEASE_S


def stop_with_parent() -> bool:
    """Where :data:`PARENT_VARIABLE` names this process's parent: have the kernel send SIGTERM when the parent ends (or
    send it now, when the parent has already gone), and drop the variable so no child of ours inherits it. Linux only;
    whether it was set up."""
    wanted = os.environ.pop(PARENT_VARIABLE, "")
    prctl = getattr(ctypes.CDLL(None), "prctl", None) if wanted and sys.platform.startswith("linux") else None
    if prctl is None:
        return False
    prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    if str(os.getppid()) != wanted:  # the parent ended before the request took effect
        os.kill(os.getpid(), signal.SIGTERM)
    return True


def init_ros(args: Sequence[str] | None) -> None:
    """``rclpy.init`` without rclpy's signal handlers (:class:`StopSignals` stops the process), with
    :data:`PARTICIPANT_PROFILE` unless a Fast DDS profile is named in the environment, and UDP only unless
    ``FASTDDS_BUILTIN_TRANSPORTS`` is set; a node started by a graph stops when the graph's process ends
    (:func:`stop_with_parent`)."""
    stop_with_parent()
    if not any(os.environ.get(name) for name in _PROFILE_VARIABLES) and PARTICIPANT_PROFILE.is_file():
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(PARTICIPANT_PROFILE)
    os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")  # see the module docstring: a killed subscriber
    rclpy.init(args=list(args) if args is not None else None, signal_handler_options=SignalHandlerOptions.NO)


class QueuedTaskAwareExecutor(MultiThreadedExecutor):
    """A :class:`~rclpy.executors.MultiThreadedExecutor` that does not spin on callbacks already queued.

    rclpy's executor yields an in-progress task again until a pool thread has *started* it; a task
    that is queued but not yet started comes straight back, is submitted again (and skipped by the
    task), and the wait never blocks: with 30 image messages/s an idle learner or controller burned
    10-75 % of a core, varying from run to run (ros2/rclpy#1452, fixed in later releases by #1547).
    Here the spinning thread yields the processor for a millisecond instead, so the pool thread can
    take the task.
    """

    def drain(self, timeout: float) -> None:
        """Let the callbacks handed to the pool run to their end (at most ``timeout`` s in all) and collect every
        outcome, so nothing runs on a node being destroyed and no task reports an exception nobody read."""
        deadline = time.monotonic() + timeout
        for future in list(getattr(self, "_futures", ())):
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.005)
            if future.done():
                try:
                    future.result()
                except Exception:  # the node is stopping: a callback cut short is expected, not a fault  # noqa: BLE001
                    pass
        pool = getattr(self, "_executor", None)
        if pool is not None:
            pool.shutdown(wait=False)

    def wait_for_ready_callbacks(self, *args: Any, **kwargs: Any) -> Any:
        while True:
            ready: Any = super().wait_for_ready_callbacks(*args, **kwargs)
            handler = ready[0]
            queued = getattr(self, "_futures", ())
            if not (any(f is handler for f in queued) and not handler.done() and not handler.executing()):
                return ready
            time.sleep(0.001)


_BUILT_IN = ("use_sim_time", "start_type_description_service")  # rclpy's own parameters


def _refuse_unknown_parameters(node: Node) -> None:
    """A parameter given for this node (file or ``-p``) that it does not declare is a typo, not a setting to ignore."""
    given = set(getattr(node, "_parameter_overrides", {}))
    unknown = sorted(n for n in given if n not in node._parameters and n not in _BUILT_IN and not n.startswith("qos_overrides."))  # noqa: SLF001
    if unknown:
        close = {n: difflib.get_close_matches(n, list(node._parameters), n=1) for n in unknown}  # noqa: SLF001
        hints = ", ".join(f"{n!r}" + (f" (did you mean {c[0]!r}?)" if c else "") for n, c in close.items())
        raise ValueError(f"unknown parameter(s) for {node.get_name()}: {hints}; it declares {sorted(node._parameters)}")  # noqa: SLF001


def spin_node(
    make: Callable[[], Node],
    name: str,
    args: Sequence[str] | None = None,
    threads: int = 4,
    errors: tuple[type[Exception], ...] = (),
) -> int:
    """Create the node with ``make`` and spin it until SIGINT, SIGTERM or SIGHUP; the node's ``close()`` runs first when
    it stops.

    ``threads`` > 1: a multi-threaded executor, for nodes whose requests (an action goal, a service
    call) block on the head while the subscriptions that feed the head must keep running. Exit
    status 2, with the reason on stderr, when a parameter (or one of ``errors``, e.g. a bad
    configuration file) is bad; 0 after a stop, however many signals came.
    """
    with StopSignals() as stop:
        try:
            init_ros(args)
        except RCLError as error:  # a malformed parameter file or argument
            print(f"{name}: bad arguments or parameter file: {error}", file=sys.stderr, flush=True)
            return 2
        refused: tuple[type[Exception], ...] = (ParameterException, ValueError, *errors)
        try:
            try:
                node = make()
                _refuse_unknown_parameters(node)
            except refused as error:
                print(f"{name}: bad parameter: {error}", file=sys.stderr, flush=True)
                return 2
            executor: Executor = QueuedTaskAwareExecutor(num_threads=threads) if threads > 1 else SingleThreadedExecutor()
            executor.add_node(node)
            next_trim = time.monotonic() + TRIM_PERIOD_S
            try:
                while not stop.is_set() and rclpy.ok():
                    executor.spin_once(timeout_sec=0.1)
                    if time.monotonic() >= min(next_trim, _SOON[0]):
                        _SOON[0] = math.inf
                        release_free_memory()
                        release_library_pages()
                        next_trim = time.monotonic() + TRIM_PERIOD_S
            except ExternalShutdownException:
                pass
            finally:
                close = getattr(node, "close", None)
                if callable(close):
                    close()  # the node's own threads and blocked requests end first
                if isinstance(executor, QueuedTaskAwareExecutor):
                    executor.drain(timeout=5.0)
                executor.shutdown(timeout_sec=5.0)
                node.destroy_node()
        finally:
            rclpy.try_shutdown()
    return 0

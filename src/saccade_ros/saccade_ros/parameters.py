"""Parameter tables: every parameter of a node declared in one place, with its description, range or allowed values.

A node lists its parameters once as ``(name, default, spec)`` rows, ``spec`` a ``ParameterDescriptor``
(:func:`floats`, :func:`ints`, :func:`text`) or a :class:`Choice` (an enumerated string), and calls
:func:`declare`. rclpy itself refuses a number outside a declared range, with the range in the
message; :func:`declare` adds one on-set check that refuses an enumerated value that is not allowed,
at start-up (``ValueError``: the node exits 2) and at run time (``ros2 param set`` answers with the
allowed values), never later at the next request.

Shell and launch values are parsed as YAML, so ``off``, ``on``, ``yes`` and ``no`` arrive as booleans:
a :class:`Choice` declares ``aliases`` for them (``lifelong_mode``: ``off`` typed at a shell arrives as
``False`` and means ``"off"``) and is dynamically typed so that rclpy lets the boolean through to the
check, which stores the string it stands for (``ros2 param get`` then shows ``off``); :func:`choice`
reads the value back as the allowed string.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

__all__ = ["Choice", "ParameterTable", "choice", "declare", "floats", "ints", "text"]


def floats(description: str, low: float, high: float, *, read_only: bool = True) -> ParameterDescriptor:
    """A floating-point parameter within ``[low, high]``."""
    return ParameterDescriptor(description=description, read_only=read_only, floating_point_range=[FloatingPointRange(from_value=low, to_value=high)])


def ints(description: str, low: int, high: int, *, read_only: bool = True) -> ParameterDescriptor:
    """An integer parameter within ``[low, high]``."""
    return ParameterDescriptor(description=description, read_only=read_only, integer_range=[IntegerRange(from_value=low, to_value=high)])


def text(description: str, *, read_only: bool = True) -> ParameterDescriptor:
    """A string, boolean or array parameter without a range."""
    return ParameterDescriptor(description=description, read_only=read_only)


@dataclass(frozen=True)
class Choice:
    """An enumerated string parameter: one of ``allowed``; ``aliases`` maps other values (e.g. YAML's ``False``
    for a typed ``off``) to allowed ones."""

    description: str
    allowed: tuple[str, ...]
    aliases: Mapping[Any, str] = field(default_factory=dict)
    read_only: bool = True

    def __post_init__(self) -> None:
        if not self.allowed:
            raise ValueError("a Choice needs at least one allowed value")
        bad = [v for v in self.aliases.values() if v not in self.allowed]
        if bad:
            raise ValueError(f"aliases must map to allowed values {self.allowed}, got {bad}")

    def descriptor(self) -> ParameterDescriptor:
        return ParameterDescriptor(
            description=f"{self.description} (one of: {', '.join(self.allowed)})",
            read_only=self.read_only,
            dynamic_typing=bool(self.aliases),
            additional_constraints=f"one of: {', '.join(self.allowed)}",
        )

    def resolve(self, name: str, value: Any) -> str:
        """The allowed value ``value`` stands for; ``ValueError`` naming the allowed values otherwise."""
        if isinstance(value, str) and value in self.allowed:
            return value
        for alias, target in self.aliases.items():
            if type(alias) is type(value) and alias == value:
                return target
        hint = ""
        if isinstance(value, bool):
            hint = " (a shell or launch file reads on/off/yes/no/true/false as booleans: quote the value)"
        raise ValueError(f"{name} must be one of {', '.join(self.allowed)}; got {value!r}{hint}")


ParameterTable = Sequence[tuple[str, object, ParameterDescriptor | Choice]]


def declare(node: Node, table: ParameterTable) -> None:
    """Declare every parameter of ``table`` on ``node`` and refuse bad enumerated values at start and when set."""
    choices = {name: spec for name, _, spec in table if isinstance(spec, Choice)}
    node.declare_parameters("", [(name, default, spec.descriptor() if isinstance(spec, Choice) else spec) for name, default, spec in table])
    for name, spec in choices.items():
        value = node.get_parameter(name).value
        resolved = spec.resolve(name, value)  # a bad value at start-up: ValueError, exit 2
        if not isinstance(value, str) and not spec.read_only:  # an alias (launch's `off` -> False): store the string
            node.set_parameters([Parameter(name, Parameter.Type.STRING, resolved)])

    def normalise(parameters: list[Parameter]) -> list[Parameter]:
        """An alias set at run time (``ros2 param set ... off`` sends False) is stored as the string it stands for."""
        out = []
        for parameter in parameters:
            spec = choices.get(parameter.name)
            if spec is not None and not isinstance(parameter.value, str):
                try:
                    parameter = Parameter(parameter.name, Parameter.Type.STRING, spec.resolve(parameter.name, parameter.value))
                except ValueError:
                    pass  # refused with the reason by the check below
            out.append(parameter)
        return out

    def check(parameters: Iterable[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            spec = choices.get(parameter.name)
            if spec is None:
                continue
            try:
                spec.resolve(parameter.name, parameter.value)
            except ValueError as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    node.add_pre_set_parameters_callback(normalise)
    node.add_on_set_parameters_callback(check)
    node._saccade_choices = choices  # type: ignore[attr-defined]  # read back by choice()  # noqa: SLF001


def choice(node: Node, name: str) -> str:
    """The allowed string the enumerated parameter ``name`` stands for (aliases resolved)."""
    choices: dict[str, Choice] = getattr(node, "_saccade_choices", {})
    if name not in choices:
        raise KeyError(f"{name} is not an enumerated parameter of {node.get_name()}: declare it with a Choice")
    return choices[name].resolve(name, node.get_parameter(name).value)

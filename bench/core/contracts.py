"""Capabilities as typed contracts: a task declares the ``typing.Protocol`` classes it
implements by inheriting them, a method lists the ones it needs.

A method names the protocols it needs of a task (``Method.requires``, or per task
``Method.requirements(task_cls)``); a task declares each protocol it implements among its
bases (``class AV(Task, Expert, StructuredTask, GraphTask)``), and :func:`declares` reads
that declaration, never the members' names. The harness knows no capability by name: for a
declared protocol it reads the members (methods with their signatures, attributes with
their annotations; an attribute with a value in the protocol is optional, that value its
default) and checks the task class against them at validation, a member inherited from the
protocol itself (its stub) counting as missing.
"""

from __future__ import annotations

import difflib
import inspect
from dataclasses import dataclass
from typing import Any, Protocol

_PROTOCOL_NOISE = frozenset(dir(Protocol)) | {
    "__annotations__", "__dict__", "__weakref__", "__protocol_attrs__",
    "__non_callable_proto_members__", "_is_protocol", "_is_runtime_protocol"}


@dataclass(frozen=True)
class Member:
    """One member of a protocol: its name, ``method`` or ``attribute``, the signature (or
    annotation) to show, the first line of its docstring, and for an optional attribute
    its default."""

    name: str
    kind: str
    signature: str
    doc: str
    optional: bool = False
    default: Any = None

    def describe(self) -> str:
        head = (f"{self.name}{self.signature}" if self.kind == "method"
                else f"{self.name}: {self.signature}")
        if self.optional:
            head += f" = {self.default!r}"
        return f"{head}" + (f" ({self.doc})" if self.doc else "")


def where(protocol: type) -> str:
    """The dotted path of a protocol (where its contract is written)."""
    return f"{protocol.__module__}.{protocol.__qualname__}"


def members(protocol: type) -> list[Member]:
    """The members a protocol declares, in the order written."""
    if not getattr(protocol, "_is_protocol", False):
        raise TypeError(f"{protocol!r} is not a typing.Protocol")
    out: list[Member] = []
    seen: set[str] = set()
    for klass in reversed([k for k in protocol.__mro__
                           if getattr(k, "_is_protocol", False) and k is not Protocol]):
        annotations = klass.__dict__.get("__annotations__", {})
        for name, value in klass.__dict__.items():
            if name in _PROTOCOL_NOISE or name in seen or name.startswith("_abc"):
                continue
            if inspect.isfunction(value):
                seen.add(name)
                sig = inspect.signature(value)
                doc = (inspect.getdoc(value) or "").split("\n")[0]
                out.append(Member(name, "method", str(sig), doc))
        for name, annotation in annotations.items():
            if name in seen:
                continue
            seen.add(name)
            optional = name in klass.__dict__
            text = annotation if isinstance(annotation, str) else getattr(
                annotation, "__name__", repr(annotation))
            out.append(Member(name, "attribute", str(text), "", optional,
                              klass.__dict__.get(name)))
    return out


def _stub(impl: Any, bases: tuple[type, ...], name: str) -> bool:
    """Whether ``impl`` is a base class's own placeholder (e.g. Task.expert)."""
    return any(impl is getattr(base, name, object()) for base in bases)


def _positional(sig: inspect.Signature) -> tuple[int, int, bool]:
    """(required, at most, *args) positional parameters of a signature, self excluded."""
    params = list(sig.parameters.values())
    if params and params[0].name in ("self", "cls"):
        params = params[1:]
    pos = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    required = sum(p.default is p.empty for p in pos)
    return required, len(pos), any(p.kind == p.VAR_POSITIONAL for p in params)


def check(cls: type, protocol: type, bases: tuple[type, ...] = ()) -> tuple[list[str], int]:
    """Problems of ``cls`` against ``protocol``, and how many of its required members
    ``cls`` implements. A problem names the member, its expected signature and where the
    contract is written; a missing member near an existing name says which."""
    problems, present = [], 0
    own = [n for n in dir(cls) if not n.startswith("_")]
    for m in members(protocol):
        impl = getattr(cls, m.name, None)
        missing = impl is None or _stub(impl, bases, m.name)
        if m.optional:
            continue
        if missing:
            near = difflib.get_close_matches(m.name, own, n=1, cutoff=0.6)
            hint = f"; {near[0]!r} is defined: a misspelling?" if near else ""
            problems.append(f"{m.describe()} is missing{hint}")
            continue
        present += 1
        if m.kind == "method":
            if not callable(impl):
                problems.append(f"{m.name} must be a method {m.name}{m.signature}, got "
                                f"{type(impl).__name__}")
                continue
            try:
                got = inspect.signature(impl)
            except (TypeError, ValueError):
                continue
            want = _positional(inspect.signature(getattr(protocol, m.name)))
            have = _positional(got)
            # the implementation must accept the protocol's positional arguments
            if not have[2] and (have[0] > want[1] or have[1] < want[0]):
                problems.append(f"{m.name} takes {got} where the contract is "
                                f"{m.name}{m.signature}")
    return problems, present


def value(obj: Any, protocol: type, name: str) -> Any:
    """An optional attribute of ``protocol`` on ``obj``: its own value, else the
    protocol's documented default."""
    spec = next((m for m in members(protocol) if m.name == name), None)
    if spec is None:
        raise AttributeError(f"{where(protocol)} declares no member {name!r}")
    return getattr(obj, name, spec.default)


def declares(obj: Any, protocol: type) -> bool:
    """Whether ``obj`` (a class or an instance) declares ``protocol``: has it among its
    bases, directly or through another protocol that extends it."""
    cls = obj if isinstance(obj, type) else type(obj)
    return protocol in cls.__mro__


def _stubs(protocol: type, bases: tuple[type, ...]) -> tuple[type, ...]:
    """``bases`` and the protocol classes of ``protocol``'s own MRO: a member found on one
    of these is a placeholder, not an implementation."""
    return (*bases, *(k for k in protocol.__mro__ if getattr(k, "_is_protocol", False)))


def implements(obj: Any, protocol: type, bases: tuple[type, ...] = ()) -> bool:
    """Whether ``obj`` (a class or an instance) declares ``protocol`` and has every required
    member of it (optional ones aside)."""
    cls = obj if isinstance(obj, type) else type(obj)
    return declares(cls, protocol) and not check(cls, protocol, _stubs(protocol, bases))[0]


def pair(method: type, task: type, base: type) -> tuple[str | None, list[str]]:
    """Whether ``method`` applies to ``task``: (skip reason, problems). A pair is skipped
    when either side's ``skip`` says so or the task does not declare a required protocol
    (:func:`declares`); it is refused (problems) when the task declares a protocol but
    misses a member of it (or has one misspelt or with the wrong arguments), or
    ``requirements`` fails."""
    for skip, why in (method.skip(task), task.skip(method)):
        if skip:
            return why, []
    try:
        protocols = method.requirements(task)
    except ValueError as err:
        return None, [str(err)]
    absent, problems = [], []
    for protocol in protocols:
        if not declares(task, protocol):
            absent.append(protocol)
            continue
        found, _ = check(task, protocol, _stubs(protocol, (base,)))
        if found:
            problems.append(f"task {task.name!r} declares {where(protocol)} but: "
                            + "; ".join(found))
    if problems:
        return None, problems
    if absent:
        names = ", ".join(_summary(p) for p in absent)
        return (f"method {method.name!r} requires {names} that task {task.name!r} does not "
                "declare"), []
    return None, []


def _summary(protocol: type) -> str:
    """``Name (member, member; module)``."""
    needed = ", ".join(m.name for m in members(protocol) if not m.optional)
    return f"{protocol.__qualname__} ({needed}; {protocol.__module__})"

"""Declared parameters of plug-ins: defaults, types, checks, and the stage they affect."""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any, Literal

ReachedStage = Literal["fit", "train", "evaluate"]
STAGE_ORDER: tuple[str, ...] = ("fit", "train", "evaluate")

_TYPE_NAMES = {bool: "bool", int: "int", float: "float", str: "str", list: "list", dict: "dict"}


class ParamError(ValueError):
    """A parameter value that does not fit its declaration (the message says why)."""


@dataclass(frozen=True)
class Param:
    """A plug-in parameter.

    ``type`` is inferred from ``default`` when not given. ``stage`` is the first stage of a
    method the parameter changes (it changes every later stage too), so that e.g. an
    evaluation-only parameter does not invalidate a fitted artifact.
    """

    default: Any
    doc: str = ""
    type: type | None = None
    choices: tuple[Any, ...] | None = None
    low: float | None = None
    high: float | None = None
    stage: ReachedStage = "fit"
    allow_inf: bool = False
    """Whether +-infinity is a meaningful value (e.g. "no limit"); refused otherwise."""

    @property
    def kind(self) -> type:
        """The value type: declared, else the type of the default."""
        if self.type is not None:
            return self.type
        if self.default is None:
            raise TypeError("Param(default=None) needs an explicit type=")
        return type(self.default)

    @property
    def type_name(self) -> str:
        return _TYPE_NAMES.get(self.kind, self.kind.__name__)

    def coerce(self, value: Any) -> Any:
        """Return ``value`` as this parameter's type, or raise ParamError saying why not."""
        kind = self.kind
        if value is None and self.default is None:
            return None
        if kind is bool:
            if not isinstance(value, bool):
                raise ParamError(f"expected bool, got {value!r} ({type(value).__name__})")
        elif kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                if isinstance(value, float) and value.is_integer():
                    value = int(value)
                else:
                    raise ParamError(f"expected int, got {value!r} ({type(value).__name__})")
        elif kind is float:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParamError(f"expected float, got {value!r} ({type(value).__name__})")
            value = float(value)
            if math.isnan(value):
                raise ParamError("expected a number, got NaN")
            if math.isinf(value) and not self.allow_inf:
                raise ParamError(f"expected a finite number, got {value!r} (this parameter "
                                 f"does not declare allow_inf=True)")
        elif kind is list:
            if not isinstance(value, list | tuple):
                raise ParamError(f"expected list, got {value!r} ({type(value).__name__})")
            value = list(value)
        elif not isinstance(value, kind):
            raise ParamError(
                f"expected {self.type_name}, got {value!r} ({type(value).__name__})"
            )
        if self.choices is not None and value not in self.choices:
            raise ParamError(f"{value!r} is not one of {list(self.choices)}")
        if self.low is not None and value < self.low:
            raise ParamError(f"{value!r} is below the minimum {self.low}")
        if self.high is not None and value > self.high:
            raise ParamError(f"{value!r} is above the maximum {self.high}")
        return value


def did_you_mean(name: str, options: list[str] | tuple[str, ...] | set[str]) -> str:
    """A ' (did you mean ...?)' suffix when a close match exists, else ''."""
    close = difflib.get_close_matches(name, sorted(options), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def resolve_params(
    declared: dict[str, Param], given: dict[str, Any], owner: str
) -> dict[str, Any]:
    """Defaults overlaid with ``given``; unknown names and bad values raise ParamError.

    The error's first word is the offending parameter name so callers can build field paths.
    """
    out = {name: p.default for name, p in declared.items()}
    for name, value in given.items():
        if name not in declared:
            valid = ", ".join(sorted(declared)) or "none"
            raise ParamError(
                f"{name}: unknown parameter of {owner}{did_you_mean(name, declared)}; "
                f"valid parameters: {valid}"
            )
        try:
            out[name] = declared[name].coerce(value)
        except ParamError as err:
            raise ParamError(f"{name}: {err}") from None
    return out

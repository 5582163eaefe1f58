"""Typed TOML loading: frozen dataclasses built from TOML tables, validated on load.

Every dataclass field may carry ``metadata={"range": (lo, hi), "unit": "...", "open": "lo|hi|both"}``;
values outside the range, unknown keys and wrong types raise :class:`ConfigError` naming the file,
the key and the allowed range, so a traffic engineer can fix the input without reading a traceback.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")

SEED_MAX = 2**31 - 1
"""Largest seed SUMO accepts (a 32-bit signed integer)."""


class ConfigError(ValueError):
    """A configuration value is missing, unknown, mistyped or out of range."""


def read_toml(path: Path) -> dict[str, Any]:
    """Read a TOML file, turning syntax errors into a :class:`ConfigError` that names the file."""
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError as err:
        raise ConfigError(f"{path}: file not found") from err
    except IsADirectoryError as err:
        raise ConfigError(f"{path}: is a folder, not a TOML file") from err
    except PermissionError as err:
        raise ConfigError(f"{path}: cannot be read (permission denied)") from err
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte {err.object[err.start]:#04x} at offset {err.start}); "
            "a TOML file must be UTF-8 text"
        ) from err
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML ({err})") from err
    except OSError as err:
        raise ConfigError(f"{path}: cannot be read ({err.strerror or err})") from err


def path_or_builtin(name_or_path: str | Path, folder: Path) -> Path | None:
    """A TOML path as given (a ``.toml`` name or an existing path), else ``folder/NAME.toml``, else None."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.exists():
        return candidate
    builtin = folder / f"{name_or_path}.toml"
    return builtin if builtin.exists() else None


def range_text(field: dataclasses.Field[Any]) -> str:
    """Human-readable allowed range of a field, e.g. ``(0, 200] km/h``."""
    lo, hi = field.metadata["range"]
    open_side = field.metadata.get("open", "")
    left = "(" if open_side in ("lo", "both") else "["
    right = ")" if open_side in ("hi", "both") else "]"
    unit = field.metadata.get("unit", "")
    return f"{left}{lo}, {hi}{right}{' ' + unit if unit else ''}"


def check_range(value: float, field: dataclasses.Field[Any], where: str) -> None:
    """Raise :class:`ConfigError` if ``value`` is NaN or infinite or lies outside the declared range."""
    if not math.isfinite(value):
        allowed = f"; allowed {range_text(field)}" if "range" in field.metadata else ""
        raise ConfigError(f"{where}: {value!r} is not a finite number{allowed}")
    if "range" not in field.metadata:
        return
    lo, hi = field.metadata["range"]
    open_side = field.metadata.get("open", "")
    below = value <= lo if open_side in ("lo", "both") else value < lo
    above = value >= hi if open_side in ("hi", "both") else value > hi
    if below or above:
        raise ConfigError(f"{where}: {value!r} is out of range; allowed {range_text(field)}")


def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _coerce(value: Any, hint: Any, where: str) -> Any:
    """Check a TOML value against a simple type hint (float, int, str, bool, optional, nested)."""
    origin = typing.get_origin(hint)
    if origin in (types.UnionType, typing.Union):
        options = [h for h in typing.get_args(hint) if h is not type(None)]
        return _coerce(value, options[0], where)
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a table, got {value!r}")
        return from_mapping(hint, value, where)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected a whole number, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, list):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        (item_hint, *_rest) = typing.get_args(hint)
        return tuple(_coerce(v, item_hint, f"{where}[{i}]") for i, v in enumerate(value))
    return value


def from_mapping(cls: type[T], data: Mapping[str, Any], where: str) -> T:
    """Build dataclass ``cls`` from a TOML table; ``where`` prefixes every message (file and table).

    Missing keys take the field default; a missing key without default, an unknown key, a wrong type
    or a value outside the declared range is a :class:`ConfigError`.
    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {unknown[0]!r}; allowed keys are {', '.join(sorted(fields))}"
        )
    hints = _field_types(cls)
    values: dict[str, Any] = {}
    for name, field in fields.items():
        key_where = f"{where}.{name}" if where else name
        if name not in data:
            no_default = field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING
            if no_default:
                raise ConfigError(f"{key_where}: missing (required)")
            continue
        value = _coerce(data[name], hints[name], key_where)
        if isinstance(value, int | float) and not isinstance(value, bool):
            check_range(float(value), field, key_where)
        values[name] = value
    instance = cls(**values)
    validate = getattr(instance, "validate", None)
    if callable(validate):
        try:
            validate()
        except ConfigError as err:
            raise ConfigError(f"{where}: {err}") from err
    return instance


def check_fields(instance: Any, where: str = "") -> None:
    """Check the declared ranges of an already built dataclass (for values made in code, not TOML)."""
    for field in dataclasses.fields(instance):
        value = getattr(instance, field.name)
        if isinstance(value, int | float) and not isinstance(value, bool):
            check_range(float(value), field, f"{where}.{field.name}" if where else field.name)

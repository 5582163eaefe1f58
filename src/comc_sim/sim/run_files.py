"""Reading earlier outputs back (a run's ``summary.json`` and tables, a batch's records).

A missing, truncated or corrupt file is a :class:`~comc_sim.config.ConfigError` that names the file
and says what is wrong with it, for the commands that read earlier outputs (``report``, ``plot``).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow.parquet as pq

from comc_sim.config import ConfigError


def read_json_object(path: Path) -> dict[str, Any]:
    """A JSON file holding one object (a run's ``summary.json``, ``task.json``, a failure record)."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as err:
        raise ConfigError(f"{path}: file not found") from err
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: not UTF-8 text (corrupt file?)") from err
    except OSError as err:
        raise ConfigError(f"{path}: cannot be read ({err.strerror or err})") from err
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ConfigError(f"{path}: not valid JSON (truncated or corrupt?): {err}") from err
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


def read_summary(path: Path) -> dict[str, Any]:
    """A run's ``summary.json``."""
    return read_json_object(path)


def read_table(path: Path, columns: list[str] | None = None) -> pd.DataFrame:
    """A Parquet table written by a run (``columns`` only, if given)."""
    if not path.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        return pd.read_parquet(path, columns=columns)
    except (OSError, ValueError, KeyError) as err:
        raise _unreadable(path, err) from err


def _unreadable(path: Path, err: Exception) -> ConfigError:
    first_line = str(err).splitlines()[0] if str(err) else type(err).__name__
    return ConfigError(f"{path}: not a readable Parquet table (truncated or corrupt?): {first_line}")


def check_tables(paths: Iterable[Path]) -> None:
    """Every path is a readable Parquet file (its footer is read, not its data)."""
    for path in paths:
        if not path.is_file():
            raise ConfigError(f"{path}: file not found")
        try:
            pq.read_schema(path)
        except (OSError, ValueError) as err:
            raise _unreadable(path, err) from err

"""Shared helpers of the Python side: keyword settings as JSON for the Rust reader."""

import json

import numpy as np


def _plain(value):
    """NumPy scalars and arrays as the plain Python values JSON can hold."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not a setting value")


def settings_json(fields):
    """The keyword settings `fields` (a dict) as the JSON object the Rust side reads."""
    try:
        return json.dumps(fields, default=_plain, allow_nan=True)
    except TypeError as e:
        raise ValueError(f"settings: {e}") from None

"""Argument checking for the gr functions: each converts one Lua value or raises.

An ArgError's message names the argument by position and name; api.py prefixes
the function and Lua adds the script's file and line.
"""
import math

from lupa import lua54

lua_type = lua54.lua_type


class ArgError(ValueError):
    """A wrong argument to a gr function or method."""


def describe(value) -> str:
    kind = lua_type(value)
    if kind == "table":
        return "a table" if unwrap(value) is None else f"a {type(unwrap(value)).__name__}"
    if value is None:
        return "nil"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, (int, float)):
        return repr(value)
    return kind or type(value).__name__


def unwrap(value):
    """The Python object inside a wrapped Lua table ({_py = obj}), else None."""
    if lua_type(value) == "table":
        return value["_py"]
    return None


def string(value, label: str) -> str:
    if not isinstance(value, str):
        raise ArgError(f"{label} must be a string, got {describe(value)}")
    return value


def number(value, label: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ArgError(f"{label} must be a number, got {describe(value)}")
    if math.isnan(value):
        raise ArgError(f"{label} is NaN")
    if math.isinf(value):
        raise ArgError(f"{label} is infinite")
    return float(value)


def boolean(value, label: str) -> bool:
    if not isinstance(value, bool):
        raise ArgError(f"{label} must be true or false, got {describe(value)}")
    return value


def positive(value, label: str) -> float:
    x = number(value, label)
    if not x > 0:
        raise ArgError(f"{label} must be positive, got {describe(value)}")
    return x


def non_negative(value, label: str) -> float:
    x = number(value, label)
    if x < 0:
        raise ArgError(f"{label} must not be negative, got {describe(value)}")
    return x


def fraction(value, label: str) -> float:
    x = number(value, label)
    if not 0.0 <= x <= 1.0:
        raise ArgError(f"{label} must be a fraction from 0 to 1, got {describe(value)}")
    return x


def integer(value, label: str, lo: int, hi: int) -> int:
    x = number(value, label)
    if x != int(x) or not lo <= x <= hi:
        raise ArgError(f"{label} must be a whole number from {lo} to {hi}, got {describe(value)}")
    return int(x)


def sequence(value, label: str) -> list:
    """A Lua array (table with keys 1..n) as a Python list."""
    if lua_type(value) != "table" or unwrap(value) is not None:
        raise ArgError(f"{label} must be a table, got {describe(value)}")
    n = len(value)
    items = [value[i] for i in range(1, n + 1)]
    if sum(1 for _ in value.keys()) != n:
        raise ArgError(f"{label} must be a list (keys 1..n)")
    return items


def vec3(value, label: str) -> tuple:
    if lua_type(value) != "table" or unwrap(value) is not None:
        raise ArgError(f"{label} must be a table of 3 numbers {{x, y, z}}, got {describe(value)}")
    items = sequence(value, label)
    if len(items) != 3:
        raise ArgError(f"{label} must have exactly 3 numbers, got {len(items)}")
    return tuple(number(x, f"{label}[{i}]") for i, x in enumerate(items, 1))


def instance_of(value, cls, label: str, what: str):
    obj = unwrap(value)
    if not isinstance(obj, cls):
        raise ArgError(f"{label} must be {what}, got {describe(value)}")
    return obj


def count(args: tuple, names: list[str]) -> None:
    if len(args) != len(names):
        raise ArgError(f"expects {len(names)} argument{'s' * (len(names) != 1)} "
                       f"({', '.join(names)}), got {len(args)}")


def label(position: int, name: str) -> str:
    return f"argument {position} ({name})"

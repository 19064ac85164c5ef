"""Parse the grid a researcher types on the sweep command line (no jax here: fast and testable).

    seeds       0-5   0,3,7   100-105        (inclusive ranges and comma lists, may be mixed)
    values      field=v1,v2,v3               (a comma list is a grid axis)
    tuples      goal_xy=8,4;0,0  or  8,4/0,0 (tuple-valued fields: ';' or '/' separates the
                                              values, ',' the components; quote ';' in a shell)
    None        start_yaw=None               (fields whose type is Optional[...])
    bool        end_at_goal=true,false       (true/false, yes/no, 1/0)

Values are parsed to the dataclass field's type (read from its annotations, the element type of
a bare `tuple` from its default). Every error names the option, the field and the bad text.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import typing

TUPLE_SEPARATORS = (";", "/")
_TRUE, _FALSE = ("true", "yes", "1"), ("false", "no", "0")
INT32_MAX = 2**31 - 1  # jax (x64 off) holds counts in int32: update_step, episode indices
MAX_SEED = 2**32 - 1  # jax.random.PRNGKey keeps 32 bits of a seed: seed 2**32 would train seed 0's run again
MAX_SEEDS = 100_000  # a typo guard (0-1000000 for 0-100): no sweep vmaps more; checked before a range expands
FLOAT32_MAX = 3.4028234663852886e38  # numpy.finfo(numpy.float32).max: jax computes in float32, past it is inf


def _split(text: str, seps) -> list:
    for sep in seps[1:]:
        text = text.replace(sep, seps[0])
    return [t.strip() for t in text.split(seps[0])]


def parse_seeds(tokens, option: str = "--seeds") -> tuple:
    """'0-5', '0,3,7', '100-105' (several tokens allowed) -> sorted-as-given unique ints."""
    seeds = []
    for token in tokens or ():
        for piece in _split(token, (",",)):
            try:
                if "-" in piece[1:]:
                    lo, hi = (int(p) for p in piece.split("-", 1))
                    if hi < lo:
                        raise ValueError
                else:
                    lo = hi = int(piece)
            except ValueError:
                raise ValueError(f"{option}: {piece!r} is not a seed or a range low-high "
                                 "(non-negative integers, e.g. 0-19 or 0,3,7)") from None
            if lo < 0:
                raise ValueError(f"{option}: seeds must be non-negative, got {piece!r}")
            if hi > MAX_SEED:
                raise ValueError(f"{option}: seeds must be <= {MAX_SEED} (a PRNG key holds 32 bits), got {piece!r}")
            if len(seeds) + hi - lo + 1 > MAX_SEEDS:
                raise ValueError(f"{option}: more than {MAX_SEEDS} seeds (at {piece!r}); a typo in a range?")
            seeds.extend(range(lo, hi + 1))
    if not seeds:
        raise ValueError(f"{option}: empty grid, give at least one seed (e.g. 0-5)")
    counts = collections.Counter(seeds)
    duplicates = sorted(s for s, n in counts.items() if n > 1)
    if duplicates:
        raise ValueError(f"{option}: seed(s) {duplicates} given more than once")
    return tuple(seeds)


def check_count(option: str, value, low: int):
    """An integer flag's value in [low, INT32_MAX], else a ValueError naming the flag."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ValueError(f"{option} must be a {'positive' if low else 'non-negative'} integer, got {value}")
    if value > INT32_MAX:
        raise ValueError(f"{option} must be <= {INT32_MAX} (an int32), got {value}")


def parse_floats(tokens, option: str) -> tuple:
    values = []
    for token in tokens or ():
        for piece in _split(token, (",",)):
            try:
                values.append(float(piece))
            except ValueError:
                raise ValueError(f"{option}: {piece!r} is not a number") from None
            if not math.isfinite(values[-1]) or not 0 < values[-1] <= FLOAT32_MAX:
                raise ValueError(f"{option}: values must be positive finite numbers, got {piece!r} "
                                 f"(float32: at most {FLOAT32_MAX:.3g})")
    if not values:
        raise ValueError(f"{option}: empty grid, give at least one value")
    if len(set(values)) != len(values):
        raise ValueError(f"{option}: a value is given more than once in {values}")
    return tuple(values)


def field_types(config) -> dict:
    """{field name: (type, default)} of a dataclass (class or instance; flax structs too)."""
    cls = config if isinstance(config, type) else type(config)
    hints = typing.get_type_hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        default = getattr(config, f.name) if not isinstance(config, type) else f.default
        out[f.name] = (hints.get(f.name, type(default)), default)
    return out


def _optional(tp):
    """(inner type, True) for Optional[inner], else (tp, False)."""
    args = typing.get_args(tp)
    if typing.get_origin(tp) is typing.Union and type(None) in args:
        rest = [a for a in args if a is not type(None)]
        return (rest[0] if len(rest) == 1 else str), True
    return tp, False


def _tuple_element_types(tp, default):
    args = typing.get_args(tp)
    if args and args[-1] is not Ellipsis:
        return args  # fixed length, e.g. Tuple[float, float]
    if args:
        return (args[0], ...)
    elements = default or ()
    element = int if elements and all(isinstance(e, int) and not isinstance(e, bool) for e in elements) else float
    return (element, ...)


def is_tuple_field(tp) -> bool:
    inner, _ = _optional(tp)
    return inner is tuple or typing.get_origin(inner) is tuple


def parse_value(text: str, tp, default, where: str):
    """One value of a field of type `tp` from its command-line text."""
    inner, optional = _optional(tp)
    text, why = text.strip(), ""
    if optional and text.lower() == "none":
        return None
    try:
        if inner is bool:
            if text.lower() not in _TRUE + _FALSE:
                raise ValueError
            return text.lower() in _TRUE
        if inner is int:
            return int(text)
        if inner is float:
            value = float(text)
            if math.isfinite(value) and abs(value) > FLOAT32_MAX:
                why = f" (beyond float32's +-{FLOAT32_MAX:.3g}: jax would make it inf)"
            if math.isnan(value) or why:
                raise ValueError
            return value
        if inner is str:
            if not text:
                raise ValueError
            return text
        if is_tuple_field(inner):
            if text in ("()", ""):
                parts = []
            else:
                parts = _split(text.strip("()"), (",",))
            types = _tuple_element_types(inner, default)
            if types[-1] is not Ellipsis and len(parts) != len(types):
                raise ValueError
            element = types[0]
            return tuple(parse_value(p, element, None, where) for p in parts)
    except ValueError:
        name = "tuple" if is_tuple_field(inner) else getattr(inner, "__name__", str(inner))
        raise ValueError(f"{where}: {text!r} is not a valid {name}"
                         + (" (or None)" if optional else "") + why
                         + (f" (expected {len(_tuple_element_types(inner, default))} comma-separated numbers)"
                            if is_tuple_field(inner) and _tuple_element_types(inner, default)[-1] is not Ellipsis
                            else "")) from None
    raise ValueError(f"{where}: fields of type {tp} cannot be set from the command line")


def parse_assignments(items, fields: dict, option: str) -> tuple:
    """['lr=1e-3,1e-2', 'goal_xy=8,4;0,0'] -> (('lr', (0.001, 0.01)), ('goal_xy', ((8., 4.), (0., 0.))))

    `fields` is {name: (type, default)}. A comma list (';' or '/' for tuple fields) is a grid axis.
    """
    axes, seen = [], set()
    for item in items or ():
        name, eq, text = item.partition("=")
        name = name.strip()
        if not eq or not name:
            raise ValueError(f"{option}: {item!r} is not field=value[,value...]")
        if name not in fields:
            raise ValueError(f"{option}: unknown field {name!r}; valid: {sorted(fields)}")
        if name in seen:
            raise ValueError(f"{option}: duplicate axis {name!r}")
        seen.add(name)
        tp, default = fields[name]
        where = f"{option} {name}"
        pieces = _split(text, TUPLE_SEPARATORS) if is_tuple_field(tp) else _split(text, (",",))
        if not text.strip() or any(p == "" for p in pieces) and not is_tuple_field(tp):
            raise ValueError(f"{where}: empty value in {text!r} (empty grid or stray comma)")
        values = tuple(parse_value(p, tp, default, where) for p in pieces)
        if len(set(values)) != len(values):
            raise ValueError(f"{where}: a value is given more than once in {text!r}")
        axes.append((name, values))
    return tuple(axes)


def format_value(value) -> str:
    """A value as the command line writes it (tuples as 'a,b', None as 'None')."""
    if isinstance(value, tuple):
        return ",".join(format_value(v) for v in value)
    if isinstance(value, float):
        return f"{value:.12g}"
    return str(value)

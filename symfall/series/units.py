r"""Units of a tracked series: frames and ``--fps``, positions and ``--scale``, velocity units.

* Time.  A time column that counts frames (named ``frame``/``frames``/``frame_number``, or stated
  in frames by ``# units: t in frames`` or ``t [frames]``) needs ``fps`` (``--fps F``, frames per
  second): t [s] = frame / F.  With ``fps`` any time column is taken to count frames, unless its
  name or a comment states a time unit (``time_ms``, ``t (s)``), which is refused as a
  contradiction, and so is one holding a value that is not a whole number (a time, not a frame
  count).  Without ``fps`` a frame column is refused (never read as seconds).
* Positions.  ``--scale VALUE UNIT`` (``0.0125cm``, ``1mm``, ``2.5e-4m``, ``12.5um``; a ``/px``
  suffix is allowed) is the length of one position unit.  A bare number is refused: the unit
  must be written.  The velocity computed from positions is then in UNIT/s (cm/s, mm/s, m/s,
  um/s).  Without ``--scale`` a position column whose name or comment states a length (``y_mm``,
  ``y [cm]``, ``# units: y in m``) gives mm/s, cm/s, m/s; one stated in pixels (``y_px``,
  ``y [px]``) gives px/s with a warning; one with no stated unit is refused.  ``--scale`` with a
  position stated in a length (``y_mm``) is refused: it is in that length already.
* Velocity columns.  The unit comes from ``# units:`` or the name (``v [mm/s]``,
  ``velocity_m_per_s``, ``v_cm_s``); ``--scale`` multiplies a velocity stated in px per time (or of
  unknown unit, taken as position units per second) into UNIT/s, ``--fps`` multiplies a
  velocity stated per frame into per second.  A velocity stated in a length only (``v_px``,
  ``v [mm]``) is refused: per frame or per second is not said.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass

from ..errors import SymfallError
from .columns import TIME_UNITS, bracket_unit, frame_name, lookup_unit

__all__ = [
    "LENGTH_UNITS",
    "PIXEL_UNITS",
    "FRAME_UNITS",
    "parse_scale",
    "parse_fps",
    "frame_like",
    "time_column",
    "TimeColumn",
    "position_unit",
    "position_velocity_unit",
    "convert_velocity",
    "check_frame_counts",
    "stated_velocity_unit",
    "named_velocity_unit",
    "ValueColumn",
    "value_column",
]

#: Length units of ``--scale`` and of position columns, their spellings → the canonical name.
LENGTH_UNITS: dict[str, str] = {
    "m": "m", "cm": "cm", "mm": "mm", "um": "um", "\u00b5m": "um", "\u03bcm": "um",
    "micron": "um", "microns": "um",
}
#: Spellings of a pixel.
PIXEL_UNITS: tuple[str, ...] = ("px", "pix", "pixel", "pixels")
#: Spellings of a frame (a time column that counts frames).
FRAME_UNITS: tuple[str, ...] = ("frame", "frames", "fr")

_SCALE = re.compile(r"^\s*(?P<value>[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)\s*"
                    r"(?P<unit>[A-Za-z\u00b5\u03bc]+)?\s*(/\s*(px|pix|pixel))?\s*$")


def mpp_scale(mpp, scale=None):
    """trackpy's ``mpp`` (microns per pixel, ``--mpp``) as a ``scale`` (``"125.0um"``): one
    pixel's length in µm, so the velocity is in µm/s; None for None.  Refused: a number that is
    not > 0, or ``mpp`` with ``scale`` (both say one pixel's length)."""
    if mpp is None:
        return scale
    if scale is not None:
        raise SymfallError("give --mpp (microns per pixel, mpp=) or --scale (scale=), not both: "
                           "each says one pixel's length")
    value = float("nan")
    if not isinstance(mpp, bool):
        try:
            value = float(mpp)
        except (TypeError, ValueError):
            pass
    if not (math.isfinite(value) and value > 0):
        raise SymfallError(f"--mpp (mpp=) takes a number of microns per pixel > 0, such as "
                           f"0.5, got {mpp!r}")
    return f"{value!r}um"


def parse_scale(scale) -> tuple[float, str] | None:
    """``--scale`` (``"0.0125cm"``, ``"1 mm"``, ``"2.5e-4m/px"``, or a ``(value, unit)`` pair) as
    (value > 0, canonical length unit); None for None.  A number without a unit is refused."""
    if scale is None:
        return None
    if isinstance(scale, (tuple, list)) and len(scale) == 2:
        text = f"{scale[0]}{scale[1]}"
    elif isinstance(scale, str):
        text = scale
    else:
        text = str(scale)
    m = _SCALE.match(text)
    value = float(m.group("value")) if m else math.nan
    if m is None or not (math.isfinite(value) and value > 0):
        raise SymfallError(f"--scale takes a length > 0 with its unit, such as 0.0125cm (one "
                           f"position unit, e.g. one pixel, is 0.0125 cm), got {text!r}")
    unit = m.group("unit")
    if unit is None:
        raise SymfallError(f"--scale {text}: give the unit of the length, such as {text}cm or "
                           f"{text}mm (a bare number is not taken as centimetres)")
    key = unit if unit in LENGTH_UNITS else unit.lower()
    if key not in LENGTH_UNITS:
        raise SymfallError(f"--scale {text}: unknown length unit {unit!r}; use m, cm, mm or um")
    return value, LENGTH_UNITS[key]


def parse_fps(fps) -> float | None:
    """``--fps`` as a float > 0 (finite); None for None."""
    if fps is None:
        return None
    try:
        value = float(fps)
    except (TypeError, ValueError, OverflowError):  # (an integer beyond the doubles)
        value = math.nan
    if isinstance(fps, bool) or not (math.isfinite(value) and value > 0):
        raise SymfallError(f"--fps must be a number of frames per second > 0, got {fps!r}")
    return value


def frame_like(name: str) -> bool:
    """True for a column name that says it counts frames (``frame``, ``frame_number``, …)."""
    unit = bracket_unit(name)
    return frame_name(name) or (unit is not None and unit.strip().lower() in FRAME_UNITS)


def _stated_time_unit(name: str, declared: dict) -> tuple[str | None, str | None]:
    """(the unit the comment, brackets or a suffix (``time_ms``) state for the time column, where
    it is stated), or (None, None)."""
    for unit, source in ((lookup_unit(declared, name), "the '# units:' comment"),
                         (bracket_unit(name), "the column name")):
        if unit is not None:
            return unit.strip(), source
    m = re.search(r"_([A-Za-z]+)$", name)
    if m and m.group(1).lower() in TIME_UNITS:
        return m.group(1), "the column name's suffix"
    return None, None


def _time_scale(name: str, declared: dict[str, str], path: str) -> tuple[int, int]:
    """(multiplier, divisor) turning the time column into seconds.

    The unit is the ``# units:`` comment's for the column, else the one in brackets at the end of
    its name (``t [ms]``), else a recognised suffix (``t_s``, ``time_ms``), else seconds.  A unit
    stated in the comment or in brackets that is not a time unit is refused.
    """
    unit, source = _stated_time_unit(name, declared)
    if unit is None:
        return (1, 1)
    key = unit if unit in TIME_UNITS else unit.lower()
    if key in TIME_UNITS:
        return TIME_UNITS[key]
    raise SymfallError(
        f"{path}: time column {name!r} is in {unit!r} ({source}), not a time unit symfall "
        f"knows ({', '.join(('s', 'ms', 'us', 'ns', 'min', 'h'))}); convert it to seconds"
    )


@dataclass(frozen=True)
class TimeColumn:
    """How a time column becomes seconds: ``unit`` as read (``"frames"`` or the stated unit),
    ``fps`` the frame rate its frame counts are divided by (None: not frames), ``scale`` the
    (multiplier, divisor) of any other unit."""

    unit: str
    fps: float | None
    scale: tuple[int, int]

    def seconds(self, column, name: str, path: str):
        """The column [s] (frame counts checked to be whole numbers first)."""
        if self.fps is not None:
            check_frame_counts(column, name, path)
            return column / self.fps
        mul, div = self.scale
        if (mul, div) == (1, 1):
            return column
        return column * mul if div == 1 else column / div


def time_column(name: str, declared: dict, fps: float | None, path: str) -> TimeColumn:
    """The time column's unit and conversion (:class:`TimeColumn`): the one door every reader
    (files, DataFrames, the chunked fit) takes to seconds; the refusals of
    :func:`_time_conversion` and :func:`_time_scale`."""
    unit, fps_used = _time_conversion(name, declared, fps, path)
    return TimeColumn(unit, fps_used, (1, 1) if fps_used is not None else
                      _time_scale(name, declared, path))


def _time_conversion(name: str, declared: dict, fps: float | None, path: str) -> tuple[str, float | None]:
    """(time unit as read: ``"frames"`` or the stated unit, the fps to divide by or None).

    Refuses frames without ``fps`` and a time unit together with ``fps`` (module docstring);
    seconds-like units are converted by :func:`_time_scale`.
    """
    stated, _ = _stated_time_unit(name, declared)
    frames = frame_like(name) or (stated is not None and stated.lower() in FRAME_UNITS)
    if fps is None:
        if frames:
            raise SymfallError(f"{path}: time column {name!r} counts frames, not a time unit: "
                               "pass --fps F (frames per second), e.g. --fps 50")
        return (stated or "s"), None
    if stated is not None and not frames:
        raise SymfallError(f"{path}: time column {name!r} is in {stated!r}, but --fps says it "
                           "counts frames; drop --fps or pick the frame column with --time-col")
    return "frames", fps


def position_unit(name: str, declared: dict) -> str | None:
    """Unit of a position column: ``"px"``, a length unit (m, cm, mm, um) or None (not stated)."""
    for unit in (lookup_unit(declared, name), bracket_unit(name)):
        if unit is not None:
            return _length_or_pixel(unit) or unit.strip()
    m = re.search(r"_([A-Za-z\u00b5\u03bc]+)$", name)
    return _length_or_pixel(m.group(1)) if m else None


def _length_or_pixel(unit: str) -> str | None:
    key = unit.strip()
    key = key if key in LENGTH_UNITS else key.lower()
    if key in LENGTH_UNITS:
        return LENGTH_UNITS[key]
    return "px" if key in PIXEL_UNITS else None


def position_velocity_unit(column: str, unit: str | None, scale: tuple[float, str] | None,
                           path: str) -> tuple[float, str]:
    """(factor to multiply the positions by, velocity unit) of a velocity from positions.

    ``--scale`` gives both; else a stated length unit gives ``UNIT/s``; pixels give ``px/s`` with
    a warning; a column with no stated unit, or one that is not a length, is refused.
    """
    if scale is not None:
        if unit in LENGTH_UNITS.values():
            raise SymfallError(f"{path}: the position {column!r} is in {unit!r} already; --scale "
                               "gives the length of one pixel (drop --scale, or rename the "
                               "column if it is in pixels)")
        return scale[0], f"{scale[1]}/s"
    if unit in LENGTH_UNITS.values():
        return 1.0, f"{unit}/s"
    if unit == "px":
        warnings.warn(f"{path}: positions {column!r} are in pixels and no --scale is given: the "
                      "velocity is in px/s (pass --scale, e.g. 0.0125cm, for cm/s)", stacklevel=4)
        return 1.0, "px/s"
    said = f"its unit {unit!r} is not a length" if unit else "no length unit is stated"
    raise SymfallError(f"{path}: position column {column!r}: {said}; pass --scale, the length "
                       "of one position unit: --scale 1cm for positions already in cm (a "
                       "calibrated Tracker export is in the unit it was calibrated in, 1mm or "
                       "1m likewise, and does not say so), --scale 0.0125cm for pixels of "
                       f"0.0125 cm; or name the column {column}_cm, {column}_px, or add a "
                       f"'# units: {column} in cm' line")


def check_frame_counts(column, name: str, path: str) -> None:
    """Refuse a time column read as frames (``--fps``) that holds a value that is not a whole
    number: it is a time (seconds, say), not a frame count."""
    import numpy as np

    values = np.asarray(column, dtype=float)
    bad = np.flatnonzero(np.isfinite(values) & (values != np.round(values)))
    if bad.size:
        raise SymfallError(f"{path}: time column {name!r} holds {values[bad[0]]:g} (data row "
                           f"{int(bad[0]) + 1}), not a whole number of frames: it is not a frame "
                           "count; drop --fps (the time is then in seconds, or in the unit its "
                           "name states)")


_LENGTH_SUFFIX = re.compile(r"_([A-Za-z\u00b5\u03bc]+)$")


def stated_velocity_unit(name: str, unit: str, path: str) -> str:
    """``unit`` (the velocity column's, as :func:`named_velocity_unit` reads it), refusing one that gives a length only (``v_px``, ``v [mm]``, ``# units: v in px``):
    per frame or per second is not said (docs/input-format.md)."""
    length = None
    if unit != "unknown" and "/" not in unit:
        length = _length_or_pixel(unit)
    elif unit == "unknown":
        m = _LENGTH_SUFFIX.search(name)
        length = _length_or_pixel(m.group(1)) if m else None
    if length is None:
        return unit
    raise SymfallError(f"{path}: velocity column {name!r} states a length only ({length!r}): "
                       f"per second or per frame is not said; state it, e.g. a '# units: "
                       f"{name} in {length}/s' line (or {length}/frame with --fps), or name the "
                       f"column like v_{length}_s; if it holds positions, pass --position-col "
                       f"{name}")


def convert_velocity(unit: str, scale: tuple[float, str] | None, fps: float | None,
                     path: str) -> tuple[float, str]:
    """(factor, unit) of a velocity column under ``--scale`` and ``--fps`` (module docstring)."""
    num, _, den = unit.partition("/") if unit != "unknown" else ("", "", "")
    factor = 1.0
    if fps is not None and den.strip().lower() in FRAME_UNITS:
        factor, den = fps, "s"
    if scale is not None:
        if num and _length_or_pixel(num) != "px":
            raise SymfallError(f"{path}: the velocity is in {unit!r} already; --scale converts "
                               "pixels (drop --scale)")
        factor, num, den = factor * scale[0], scale[1], den or "s"
    if not num:
        return factor, "unknown"
    if _length_or_pixel(num) == "px" and scale is None:
        warnings.warn(f"{path}: the velocity is in {num}/{den} and no --scale is given (pass "
                      "--scale, e.g. 0.0125cm, for cm/s)", stacklevel=4)
    return factor, f"{num}/{den}"


def named_velocity_unit(name: str, declared: dict[str, str] | None = None) -> str:
    """Unit of the velocity column: a ``# units:`` comment naming the column, else the column
    name (``v [m/s]``, ``velocity_m_per_s``), else ``"unknown"``."""
    unit = lookup_unit(declared or {}, name)
    if unit is not None:
        return unit
    unit = bracket_unit(name)
    if unit is not None:
        return unit
    m = re.search(r"_([A-Za-z]+)_per_([A-Za-z]+)$", name) or re.search(
        r"_(m|cm|mm|um|px)_(s|ms|min|frame)$", name, re.IGNORECASE)
    if m:
        return f"{m.group(1)}/{m.group(2)}"
    return "unknown"


@dataclass(frozen=True)
class ValueColumn:
    """How the second column becomes the velocity: ``role`` ``"velocity"`` or ``"position"``;
    ``unit`` as stated (a velocity's unit text or ``"unknown"``; a position's ``"px"``, a length
    or None); ``factor`` the multiplier (a velocity's values, or a position's differences, by
    the length per position unit); ``velocity_unit`` the velocity's unit once converted."""

    role: str
    unit: str | None
    factor: float
    velocity_unit: str


def value_column(name: str, declared: dict, *, position: bool, scale, fps, path: str,
                 unit: str | None = None, named: bool = True) -> ValueColumn:
    """The second column's unit and conversion (:class:`ValueColumn`): the one door files and
    DataFrames take from a column's name (``named``; arrays have none), its ``# units:`` line
    (``declared``) or an explicit ``unit``, with ``--scale`` (parsed) and ``--fps``."""
    if position:
        stated = unit if unit is not None or not named else position_unit(name, declared)
        factor, vunit = position_velocity_unit(name, stated, scale, path)
        return ValueColumn("position", stated, factor, vunit)
    stated = unit if unit is not None else (
        stated_velocity_unit(name, named_velocity_unit(name, declared), path) if named
        else "unknown")
    factor, vunit = convert_velocity(stated, scale, fps, path)
    return ValueColumn("velocity", stated, factor, vunit)

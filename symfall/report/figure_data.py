r"""What a figure shows, as numbers: a digest of the arrays a matplotlib figure plots.

A PNG file is not reproducible across machines (font rasterisation, anti-aliasing, the last bits
of every coordinate), but what was plotted is: :func:`figure_digest` reads the figure's own
objects, axes by axes, and records for every plotted array its length and a few summary
numbers.  ``report.json`` carries the digest of each figure under ``figure_data`` (figure
number → digest), so a report can be compared with another by what its figures show, and a
user can check a figure's numbers without reading pixels.

The digest of an array ``x`` of ``n`` finite values (:func:`array_digest`):
``{"n", "nan", "min", "max", "mean", "sd", "ramp"}`` where ``nan`` counts the non-finite
entries and ``ramp`` = mean(x·t), t rising linearly from −1 to 1 over the array's order (it
changes when the values are reordered, which the other five do not see).  Each axes records
its title, labels, limits, the texts drawn on it, and its artists: lines (x and y), collections
(the points of scatters, the vertices of filled areas and line collections), bars and other
patches (their corners), images (their pixel values); each artist with its label (the legend's
entry, or None).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["DIGEST_KEYS", "array_digest", "figure_digest"]

#: The numbers of an array's digest, in order.
DIGEST_KEYS = ("n", "nan", "min", "max", "mean", "sd", "ramp")


def array_digest(values) -> dict:
    """The digest of ``values`` (any array-like, flattened in C order): see the module."""
    x = np.asarray(values, dtype=float).ravel()
    good = np.isfinite(x)
    y = x[good]
    if y.size == 0:
        return {"n": int(x.size), "nan": int(x.size - y.size), "min": None, "max": None,
                "mean": None, "sd": None, "ramp": None}
    t = np.linspace(-1.0, 1.0, y.size) if y.size > 1 else np.zeros(1)
    return {"n": int(x.size), "nan": int(x.size - y.size), "min": float(y.min()),
            "max": float(y.max()), "mean": float(y.mean()), "sd": float(y.std()),
            "ramp": float(np.mean(y * t))}


def _label(artist) -> str | None:
    label = artist.get_label()
    return None if not label or str(label).startswith("_") else str(label)


def _pair(xy) -> dict:
    xy = np.asarray(xy, dtype=float).reshape(-1, 2) if np.size(xy) else np.zeros((0, 2))
    return {"x": array_digest(xy[:, 0]), "y": array_digest(xy[:, 1])}


def _lines(ax) -> list[dict]:
    return [{"kind": "line", "label": _label(line), **_pair(line.get_xydata())}
            for line in ax.get_lines()]


def _collections(ax) -> list[dict]:
    out = []
    for coll in ax.collections:
        offsets = np.asarray(coll.get_offsets(), dtype=float)
        paths = coll.get_paths()
        if type(coll).__name__ == "PathCollection" and offsets.size:  # a scatter: its points
            points = offsets
        else:  # filled areas, line collections, quad meshes: the vertices of their paths
            points = (np.concatenate([p.vertices for p in paths]) if paths
                      else np.zeros((0, 2)))
        entry = {"kind": type(coll).__name__, "label": _label(coll), **_pair(points)}
        array = coll.get_array()
        if array is not None:
            entry["values"] = array_digest(np.ma.filled(np.ma.asarray(array, dtype=float),
                                                        math.nan))
        out.append(entry)
    return out


def _patches(ax) -> list[dict]:
    """Bars, histograms, shaded spans and other patches: their corners, one kind at a time."""
    kinds: dict[str, list] = {}
    labels: dict[str, str | None] = {}
    for patch in ax.patches:
        kind = type(patch).__name__
        path = patch.get_path().transformed(patch.get_patch_transform())
        kinds.setdefault(kind, []).append(path.vertices)
        labels.setdefault(kind, _label(patch))
        if labels[kind] is None:
            labels[kind] = _label(patch)
    return [{"kind": kind, "label": labels[kind], "count": len(v),
             **_pair(np.concatenate(v))} for kind, v in kinds.items()]


def _images(ax) -> list[dict]:
    return [{"kind": "image", "label": _label(im),
             "values": array_digest(np.ma.filled(np.ma.asarray(im.get_array(), dtype=float),
                                                 math.nan))}
            for im in ax.images]


def _axes(ax) -> dict[str, Any]:
    legend = ax.get_legend()
    return {
        "title": ax.get_title(), "xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(),
        "xscale": ax.get_xscale(), "yscale": ax.get_yscale(),
        "xlim": [float(v) for v in ax.get_xlim()], "ylim": [float(v) for v in ax.get_ylim()],
        "legend": None if legend is None else [t.get_text() for t in legend.get_texts()],
        "texts": [t.get_text() for t in ax.texts],
        "artists": _lines(ax) + _collections(ax) + _patches(ax) + _images(ax),
    }


def figure_digest(fig) -> dict:
    """The digest of the matplotlib figure ``fig``: its title (``suptitle``, or ``""``) and
    every visible axes' :func:`_axes` record, in the figure's order."""
    suptitle = fig._suptitle  # (Figure.get_suptitle is matplotlib >= 3.8; symfall needs 3.7)
    return {"title": suptitle.get_text() if suptitle is not None else "",
            "axes": [_axes(ax) for ax in fig.get_axes() if ax.get_visible()]}

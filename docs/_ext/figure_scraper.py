"""A sphinx-gallery image scraper for the matplotlib figures symfall returns.

symfall draws with ``matplotlib.figure.Figure`` directly (never through pyplot, so that it
needs no GUI backend), so sphinx-gallery's own matplotlib scraper, which asks pyplot for its
figures, does not see them.  :class:`FigureScraper` finds, after each code block, every
``Figure`` the example's namespace holds or the block's last expression returned, and not yet
shown, and saves each as the block's image.
"""

from __future__ import annotations

import weakref


class FigureScraper:
    """Save the new ``Figure`` objects of a code block (sphinx-gallery's scraper protocol)."""

    def __init__(self):
        self._seen: weakref.WeakSet = weakref.WeakSet()

    def __repr__(self) -> str:  # sphinx-gallery hashes the configuration by its repr
        return "FigureScraper()"

    def __call__(self, block, block_vars, gallery_conf):
        from matplotlib.figure import Figure
        from sphinx_gallery.scrapers import figure_rst

        namespace = block_vars.get("example_globals") or {}
        candidates = [*namespace.values(), block_vars.get("___", None)]
        figures = []
        for value in candidates:
            if isinstance(value, Figure) and value not in self._seen:
                self._seen.add(value)
                figures.append(value)
        paths = []
        for fig, path in zip(figures, block_vars["image_path_iterator"]):
            fig.savefig(path, dpi=96)
            paths.append(path)
        return figure_rst(paths, gallery_conf["src_dir"])


def _get_sg_image_scraper():
    """What sphinx-gallery calls for ``image_scrapers = ("figure_scraper",)``."""
    return FigureScraper()

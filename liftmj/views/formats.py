"""The figures' file formats: the option a user names, apart from the drawing code.

`liftmj.views.figure` draws and saves with matplotlib, which takes ~0.4 s to import; the
pipeline's options, the API and the CLI check a format here, so that a run without plots
(a batch worker with ``--no-plots``) never imports it.
"""

from __future__ import annotations

import enum

from liftmj._check import choice


class FigureFormat(enum.StrEnum):
    """The file format of the figures."""

    PNG = "png"  # raster at `liftmj.views.figure.DPI`
    SVG = "svg"  # vector
    PDF = "pdf"  # vector


def figure_format(value: str | FigureFormat, field: str = "figure format") -> FigureFormat:
    """A figure format from its name.

    Raises:
        InputError: not png, svg or pdf.
    """
    return choice(field, value, FigureFormat)

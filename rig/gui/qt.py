"""The one place the window picks its Qt binding: PySide6, through pyqtgraph."""

from __future__ import annotations

import os

os.environ.setdefault("PYQTGRAPH_QT_LIB", "PySide6")

import pyqtgraph as pg  # noqa: E402
from pyqtgraph.Qt import QtCore, QtGui, QtWidgets  # noqa: E402

pg.setConfigOptions(antialias=False, background="w", foreground="k", imageAxisOrder="row-major")
# white plots with black text read well on a screen and in the docs' screenshots; images
# are (row = line along Y, column = X), as the run file stores them

__all__ = ["QtCore", "QtGui", "QtWidgets", "pg"]

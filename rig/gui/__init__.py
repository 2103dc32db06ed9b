"""`rig gui`: the operator console (pyqtgraph on Qt/PySide6), a client of the engine.

rig/gui/window.py assembles it; the run itself goes on in a child process
(engine_process.py, docs/adr/0008-gui-engine-process.md). Importing this package does
not import Qt: the modules that draw do, when the window is made.
"""

"""The operator console: run panel, live plots, status bar, catalogue.

The window is a client of the engine. A run goes on in a child process
(rig/gui/engine_process.py, ADR 0008); the window drains its events on a timer and
redraws what changed, and follows the run file for what events do not carry (the raw
streams, the scan images). An opened file, or one another process is writing
(`--follow`), is shown from the file alone, read-only.
"""

from __future__ import annotations

import time
from pathlib import Path

from rig.engine.events import Event
from rig.errors import UsageError
from rig.gui.background import BackgroundReads, clip, wait_drawing
from rig.gui.catalogue_view import CatalogueView
from rig.gui.engine_process import (
    Ended,
    EngineHealth,
    EngineProcess,
    Refused,
    RunRequest,
    check_request,
    usage_text,
)
from rig.gui.file_watch import snapshot, streams
from rig.gui.loop_health import watchdog_timeout_s
from rig.gui.plots_scan import LineProfilePlot, RasterImage
from rig.gui.plots_sweep import DisplacementPlot, RawPlot, TracePlot
from rig.gui.qt import QtCore, QtGui, QtWidgets
from rig.gui.queue_view import QueueView
from rig.gui.run_data import RunData
from rig.gui.run_panel import RunPanel
from rig.gui.status_bar import RunStatusBar

UI_PERIOD_MS = 33
"""Events drained and plots redrawn at up to 30 frames per second."""
FILE_PERIOD_MS = 500
"""The run file is re-read twice a second (the writer flushes every 0.15 s)."""
STOP_WAIT_S = 30.0
"""How long closing the window waits for a stopped run's shutdown before giving up."""


class _FrameCounter(QtCore.QObject):
    """Counts frames: paints of the regulation plot that showed newly drawn data (a
    repaint of the same picture, or a second paint of one redraw, is not a frame)."""

    def __init__(self) -> None:
        super().__init__()
        self.frames = 0
        self.pending = False

    def eventFilter(self, obj, event) -> bool:  # noqa: N802 - Qt's name
        if event.type() == QtCore.QEvent.Type.Paint and self.pending:
            self.frames += 1
            self.pending = False
        return False


def _declared_shape(protocol: str) -> str:
    """The shape a protocol declares (sweep, ramp, scan, ...): which plots its run needs."""
    from rig.protocols.registry import protocol as registered

    return registered(protocol).shape


class RigWindow(QtWidgets.QMainWindow):
    run_ended = QtCore.Signal(str)
    """Emitted with the final status once a run started here has ended."""
    queue_ended = QtCore.Signal(str)
    """Emitted once a queue started here has ended: "complete", or why not."""

    def __init__(
        self,
        *,
        runs_dir: str | Path = "runs",
        config: str | None = None,
        backend: str | None = None,
        pace: str = "realtime",
        seed: int | None = None,
    ) -> None:
        super().__init__()
        self.setWindowTitle("rig — AFM air-stream rig")
        self.runs_dir = Path(runs_dir)
        self.config_path = config
        self.backend = backend
        self.pace = pace
        self.seed = seed
        self.mode = "idle"
        self.data = RunData()
        self.engine: EngineProcess | None = None
        self.reads = BackgroundReads()
        """Every read of a file or folder: on its own thread (rig/gui/background.py)."""
        self._pending = None
        self._ending = ""
        self._followed: Path | None = None
        self.stop_signal = ""
        """Set by a stop signal's handler (rig/gui/app.py); the timer closes the window."""
        self._drawn_revision = -1
        self.confirm_stop = self._ask_stop
        """Asked when the window is closed during a run; tests replace it."""

        self.panel = RunPanel()
        self.panel.start_requested.connect(self.start_run)
        self.panel.pause_toggled.connect(self.toggle_pause)
        self.panel.stop_requested.connect(self.stop_run)
        self.panel.setMaximumWidth(330)

        self.trace = TracePlot()
        self.displacement = DisplacementPlot()
        self.raw = RawPlot()
        self.line = LineProfilePlot()
        self.image = RasterImage()
        self.log = QtWidgets.QListWidget()
        self.plots = QtWidgets.QWidget()
        self._grid = grid = QtWidgets.QGridLayout(self.plots)
        grid.addWidget(self.trace.widget, 0, 0)
        grid.addWidget(self.displacement.widget, 0, 1)
        grid.addWidget(self.line.widget, 0, 1)
        grid.addWidget(self.raw.widget, 1, 0)
        grid.addWidget(self.log, 1, 1)
        grid.addWidget(self.image.widget, 1, 1)
        self._show_kind("sweep")

        self.catalogue = CatalogueView(
            self.runs_dir, self._open_asked, read=lambda work: wait_drawing(self.reads.submit(work))
        )
        self.queue_view = QueueView()
        self.queue_index: int | None = None
        self.queue_stop_asked = False
        self._wire_queue()
        self.tabs = QtWidgets.QTabWidget()
        self.tabs.addTab(self.plots, "Live")
        self.tabs.addTab(self.catalogue, "Catalogue")
        self.tabs.addTab(self.queue_view, "Queue")
        self.tabs.currentChanged.connect(
            lambda i: self.catalogue.refresh() if self.tabs.widget(i) is self.catalogue else None
        )
        splitter = QtWidgets.QSplitter()
        splitter.addWidget(self.panel)
        splitter.addWidget(self.tabs)
        splitter.setStretchFactor(1, 1)
        self.setCentralWidget(splitter)
        self.status = RunStatusBar(self.statusBar())

        self.frame_counter = _FrameCounter()
        self.trace.widget.viewport().installEventFilter(self.frame_counter)
        self.ui_timer = QtCore.QTimer(self)
        self.ui_timer.timeout.connect(self._tick)
        self.ui_timer.start(UI_PERIOD_MS)
        self.file_timer = QtCore.QTimer(self)
        self.file_timer.timeout.connect(self._read_file)
        self.file_timer.start(FILE_PERIOD_MS)
        self._shortcuts()
        self.resize(1500, 920)
        self._redraw()

    # -- keyboard ----------------------------------------------------------------------
    def _shortcuts(self) -> None:
        for keys, action in (
            ("Ctrl+R", self.start_run),
            ("Ctrl+P", self.toggle_pause),
            ("Ctrl+.", self.stop_run),
            ("Ctrl+O", self._open_dialog),
            ("Ctrl+1", lambda: self.tabs.setCurrentIndex(0)),
            ("Ctrl+2", lambda: self.tabs.setCurrentIndex(1)),
            ("Ctrl+3", lambda: self.tabs.setCurrentIndex(2)),
            ("F5", self.catalogue.refresh),
            ("Ctrl+Q", self.close),
        ):
            QtGui.QShortcut(QtGui.QKeySequence(keys), self, action)

    def _show_kind(self, shape: str) -> None:
        """The panels a run of this shape has (rig/engine/protocol.py, SHAPES): Fig. 7 only
        for a table of steps or bins, the line and image only for a scan."""
        scan = shape == "scan"
        table = shape in ("sweep", "ramp")
        self.displacement.widget.setVisible(table)
        self.log.setVisible(not scan)
        # without Fig. 7 the event log takes its place too, rather than leave it blank
        self._grid.addWidget(self.log, 1 if table else 0, 1, 1 if table else 2, 1)
        self.line.widget.setVisible(scan)
        self.image.widget.setVisible(scan)

    # -- a run started here ------------------------------------------------------------
    @property
    def running(self) -> bool:
        return self.engine is not None and not self.engine.finished

    def start_run(self) -> bool:
        """Check the form and the whole plan, then start the run in a child process."""
        if self.running:
            return False
        form = self.panel.form
        if not form.validate():
            return False
        options = {
            "out": str(self.runs_dir),
            "backend": self.backend,
            "seed": self.seed,
            "pace": self.pace,
            **self.panel.metadata(),
        }
        request = RunRequest(self.panel.protocol_name, form.values(), options, self.config_path)
        try:
            check_request(request)
        except UsageError as exc:
            form.show_problem(usage_text(exc))
            return False
        self._launch(request)
        return True

    def _launch(self, request: RunRequest) -> None:
        """A checked request, started in its own engine process."""
        self._reset(mode="live")
        self.data.health.paced = self.pace == "realtime"
        self.data.health.watchdog_timeout_s = watchdog_timeout_s(self.config_path)
        self.data.protocol = request.protocol
        self.data.shape = _declared_shape(request.protocol)
        self._show_kind(self.data.shape)
        self.engine = EngineProcess(request)
        self.panel.set_running(True)
        self.panel.message.setText(f"starting {request.protocol} …")

    # -- a queue started here ----------------------------------------------------------
    def _wire_queue(self) -> None:
        view = self.queue_view
        view.start_requested.connect(self.start_queue)
        view.stop_requested.connect(self.stop_queue)
        view.show_entry.connect(self.show_queue_entry)
        view.buttons["Add"].clicked.connect(lambda: view.add(self.form_as_entry()))
        view.buttons["Update"].clicked.connect(self._update_queue_entry)
        self.run_ended.connect(self._queue_run_ended)

    def form_as_entry(self):
        """The run panel's protocol, form and sample/operator/note as a queue entry."""
        from rig.engine.queue import QueueEntry

        meta = {k: v for k, v in self.panel.metadata().items() if v}
        return QueueEntry(self.panel.protocol_name, self.panel.form.values(), meta)

    def _update_queue_entry(self) -> None:
        i = self.queue_view.selected
        if i >= 0 and self.queue_index is None:
            old = self.queue_view.queue.entries[i]
            entry = self.form_as_entry()
            options = {k: v for k, v in old.options.items() if k not in entry.options}
            entry = type(entry)(entry.protocol, entry.values, {**options, **entry.options},
                                old.label, old.config)  # fmt: skip
            self.queue_view.replace(i, entry)

    def show_queue_entry(self, index: int) -> None:
        """A queue row in the run panel: its protocol's form with its values."""
        if self.running:
            return
        entry = self.queue_view.queue.entries[index]
        self.panel.select(entry.protocol)
        for name, value in entry.values.items():
            if name in self.panel.form.editors:
                self.panel.form.set_value(name, str(value))
        for name, widget in (
            ("sample_name", self.panel.sample_name),
            ("operator", self.panel.operator),
            ("note", self.panel.note),
        ):
            widget.setText(str(entry.options.get(name, "")))  # fmt: skip

    def _queue_request(self, index: int) -> RunRequest:
        queue = self.queue_view.queue
        entry = queue.entries[index]
        config = entry.config or self.config_path
        if entry.config and queue.path and not Path(entry.config).is_absolute():
            config = str(queue.path.parent / entry.config)
        options = {
            "out": str(self.runs_dir),
            "backend": self.backend,
            "seed": self.seed,
            "pace": self.pace,
            **entry.options,
            "queue": queue.place(index),
        }
        return RunRequest(entry.protocol, dict(entry.values), options, config)

    def start_queue(self) -> bool:
        """Check every run of the queue, then start the first; the next starts when one
        ends (a stop, or a run that did not complete, ends the queue)."""
        view = self.queue_view
        if self.running or not view.queue.entries:
            return False
        try:
            for i in range(len(view.queue.entries)):
                check_request(self._queue_request(i))
        except UsageError as exc:
            view.message.setText(f"queue run {i + 1}: {usage_text(exc)}")
            return False
        view.set_queue(view.queue)  # every status back to pending
        view.message.setText("")
        self.queue_stop_asked = False
        view.set_running(True)
        self._start_queue_run(0)
        return True

    def _start_queue_run(self, index: int) -> None:
        self.queue_index = index
        self.queue_view.mark(index, "running")
        self._launch(self._queue_request(index))

    def stop_queue(self) -> None:
        if self.queue_index is not None:
            self.queue_stop_asked = True
            self.stop_run()

    def _queue_run_ended(self, status: str) -> None:
        index = self.queue_index
        if index is None:
            return
        view = self.queue_view
        view.mark(index, status, self.data.path)
        last = index + 1 == len(view.queue.entries)
        failed = status != "complete" and view.queue.on_failure == "stop"
        if self.queue_stop_asked or failed or last:
            for later in range(index + 1, len(view.queue.entries)):
                view.mark(later, "skipped")
            self.queue_index = None
            view.set_running(False)
            ended = "complete" if status == "complete" and last else f"run {index + 1} {status}"
            view.message.setText(f"queue ended: {ended}")
            self.queue_ended.emit(ended)
            return
        QtCore.QTimer.singleShot(0, lambda: self._start_queue_run(index + 1))

    def toggle_pause(self) -> None:
        if not self.running:
            return
        if self.data.paused or self.panel.pause_button.text() == "Resume":
            self.engine.resume()
            self.panel.set_running(True, paused=False)
        else:
            self.engine.pause()
            self.panel.set_running(True, paused=True)

    def stop_run(self) -> None:
        if self.running:
            self.engine.stop()
            self.panel.message.setText("stopping: the shutdown switches the pump off …")

    def _tick(self) -> None:
        if self.stop_signal and self.isVisible():
            self.confirm_stop = lambda: True  # Ctrl-C or SIGTERM at the terminal: no asking
            self.close()
            return
        if self._pending is not None and self._pending[1].done.is_set():
            self._apply_read()
        if self.engine is not None:
            self._take(self.engine.poll())
            if self.engine.died_silently() and self.mode == "live":
                self.data.status = "failed"
                self.data.error = f"the run's process ended with code {self.engine.exitcode}"
                self._finish("failed")
        if self.data.revision != self._drawn_revision:
            self._redraw()

    def _take(self, items: list) -> None:
        for item in items:
            if isinstance(item, Event):
                self.data.apply(item)
                if item.kind != "block":
                    self.log.addItem(item.message)
                if item.kind == "run-started":
                    self.panel.message.setText(f"writing {item.path}")
                    self._show_kind(self.data.shape)  # the shape the engine announced
            elif isinstance(item, EngineHealth):
                self.data.events_dropped = item.events_dropped
                self.data.revision += 1
            elif isinstance(item, Refused):
                self.panel.form.show_problem(item.message)
                self.data.status, self.data.error = "refused", item.message
                self._finish("refused")
            elif isinstance(item, Ended):
                self.data.status, self.data.error = item.status, item.error
                self._ending = item.status  # finished once its last data is read
                self._read_file(final=True)
                if self._pending is None:
                    self._finish(item.status)
        if len(items) and self.log.count() > 500:
            for _ in range(self.log.count() - 500):
                self.log.takeItem(0)
        if any(isinstance(i, Event) and i.kind != "block" for i in items):
            self.log.scrollToBottom()

    def _finish(self, status: str) -> None:
        self.panel.set_running(False)
        self.panel.message.setText(
            clip(f"run {status}" + (f": {self.data.error}" if self.data.error else ""))
        )
        self.data.revision += 1
        self.mode = "ended"
        self._redraw()
        self.run_ended.emit(status)

    # -- files -------------------------------------------------------------------------
    def open_file(self, path: Path) -> None:
        """Show a finished (or any) run file's plots from the file alone (read on the
        reads thread; the window goes on drawing meanwhile). RunFileError if it cannot."""
        if self.running:
            self.panel.message.setText("a run is going on: stop it before opening another")
            return
        self._reset(mode="file")
        self._show_file(*wait_drawing(self.reads.submit(lambda: snapshot(path, follow=False))))
        self.tabs.setCurrentIndex(0)

    def follow_file(self, path: Path) -> None:
        """Watch a run another process is writing (SWMR, read-only), as it grows."""
        self._reset(mode="follow")
        self._show_file(*wait_drawing(self.reads.submit(lambda: snapshot(path, follow=True))))
        self._followed = Path(path)

    def _open_asked(self, path: Path) -> None:
        """Open from the catalogue or the dialog: a file that cannot be read is said so."""
        from rig.runfile.reader import RunFileError

        try:
            self.open_file(path)
        except RunFileError as exc:
            self.mode = "idle"
            self.panel.message.setText(clip(str(exc)))

    def _show_file(self, data: RunData, lines: list[str]) -> None:
        first = data.path != self.data.path  # a followed file's refreshes leave the form be
        data.revision = self.data.revision + 1
        self.data = data
        if self.log.count() != len(lines):
            self.log.clear()
            self.log.addItems([clip(line) for line in lines])
        if first:
            self.panel.show_run_of(data.protocol, data.parameters, data.run_metadata)
        self._show_kind(self.data.shape)
        self.setWindowTitle(clip(f"rig — {self.data.path}", 200))
        self._redraw()

    def _read_file(self, final: bool = False) -> None:
        """Live: the raw streams and images from the file being written. Follow: all.
        One read at a time, on the reads thread; applied on the timer when done (`final`:
        the run's last data, after its end, even if a read is in flight)."""
        if self._pending is not None and not final:
            return
        if self.mode == "follow" and self._followed is not None:
            path = self._followed
            job = self.reads.submit(lambda: snapshot(path, follow=True))
            self._pending = ("follow", job)
        elif self.mode == "live" or (self.mode == "ended" and final):
            if not self.data.path:
                return
            path, shape = self.data.path, self.data.shape
            self._pending = ("streams", self.reads.submit(lambda: streams(path, shape)))
        else:
            return

    def _apply_read(self) -> None:
        from rig.runfile.reader import RunFileError

        kind, job = self._pending
        self._pending = None
        try:
            result = job.outcome()
        except (RunFileError, OSError, KeyError) as exc:  # caught mid-write: next time
            self.panel.message.setText(clip(f"reading the run file: {exc}"))
            result = None
        if result is not None:
            self._apply(kind, result)
        if self._ending and kind == "streams":
            status, self._ending = self._ending, ""
            self._finish(status)

    def _apply(self, kind: str, result) -> None:
        if kind == "follow" and self.mode == "follow":
            self._show_file(*result)
        elif kind == "streams" and self.mode in ("live", "ended"):
            data = self.data
            data.raw_volts, data.raw_time_s = result.raw_volts, result.raw_time_s
            data.sample_rate_hz = result.sample_rate_hz
            if data.is_scan:
                data.images = result.images
            if data.is_ramp and result.bins:
                data.bins = result.bins
            data.revision += 1

    def _open_dialog(self) -> None:
        name, _ = QtWidgets.QFileDialog.getOpenFileName(
            self, "Open a run file", str(self.runs_dir), "Run files (*.h5 *.hdf5 *.nxs)"
        )
        if name:
            self._open_asked(Path(name))

    def _reset(self, mode: str) -> None:
        self._pending = None  # a read in flight for what was shown is left to end unseen
        self._ending = ""
        self._followed = None
        if self.engine is not None and not self.running:
            self.engine.close()
            self.engine = None
        self.mode = mode
        self.data = RunData()
        self.log.clear()
        self.line.reset()
        self._drawn_revision = -1

    # -- drawing -----------------------------------------------------------------------
    def _redraw(self) -> None:
        self._drawn_revision = self.data.revision
        self.trace.show(self.data)
        if self.data.is_scan:
            self.line.show(self.data)
            self.image.show(self.data)
        else:
            self.displacement.show(self.data)
        self.raw.show(self.data)
        self.status.show(self.data, self.mode)
        self.frame_counter.pending = True

    def screenshot(self, path: str | Path) -> Path:
        """The whole window as a new PNG (after a redraw of what is pending)."""
        self._redraw()
        QtWidgets.QApplication.processEvents()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        image = QtCore.QByteArray()
        buffer = QtCore.QBuffer(image)
        buffer.open(QtCore.QIODevice.OpenModeFlag.WriteOnly)
        if not self.grab().save(buffer, "PNG"):
            raise OSError(f"could not make the screenshot {path}")
        with open(path, "xb") as f:  # never over an existing file (FileExistsError)
            f.write(bytes(image.data()))
        return path

    # -- closing -----------------------------------------------------------------------
    def _ask_stop(self) -> bool:
        answer = QtWidgets.QMessageBox.question(
            self,
            "A run is going on",
            "Stop the run and close? The run ends through the normal shutdown (pump off).",
        )
        return answer == QtWidgets.QMessageBox.StandardButton.Yes

    def closeEvent(self, event) -> None:  # noqa: N802 - Qt's name
        if self.running:
            if not self.confirm_stop():
                event.ignore()
                return
            self.engine.stop(self.stop_signal or "stopped by the operator")
            deadline = time.monotonic() + STOP_WAIT_S
            while self.running and time.monotonic() < deadline:
                self._take(self.engine.poll())
                QtWidgets.QApplication.processEvents()
                time.sleep(0.02)
        if self.engine is not None:
            self.engine.join(5.0)
        self.reads.close()
        self.ui_timer.stop()
        self.file_timer.stop()
        event.accept()

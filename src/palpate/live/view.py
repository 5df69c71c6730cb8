"""A live 3-D view with rerun (the optional extra ``palpate[live]``).

The estimator loop only *offers* frames (:meth:`LiveView.offer`: one non-blocking write
of 152 bytes to a pipe). A viewer *process* reads them, shows the newest and counts the
ones it skipped; a frame that finds the pipe full is dropped and counted too. A process,
not a thread: the viewer's Python work (rerun logging, the shape estimate) would
otherwise hold the GIL for milliseconds at a time and delay the packets that came
meanwhile. The viewer recomputes the backbone shape of each frame it shows with its own
:class:`~palpate.rod.Estimator` (``shape_points`` points): the estimates written to the
file never depend on whether a view is open.

Logged entities (base frame, metres): ``probe/backbone`` (line strip), ``probe/contact``
(point), ``probe/tip_force`` (arrow at the contact point, ``force_scale`` m per N), and
the time series ``force/fx, fy, fz`` [N], ``contact/px, py, pz`` [m],
``pressure/p1, p2, p3`` [kPa] on the timeline ``t`` [s].
"""

from __future__ import annotations

import importlib.util
import os
import pickle
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["LiveView", "ViewUnavailable", "display_available"]

#: one frame: t, pressures (3), base wrench (6), contact (3), tip wrench (6)
_FRAME = struct.Struct("=19d")
#: the viewer's counters, sent back after each frame: shown, skipped (a newer frame was
#: waiting), errors
_COUNTS = struct.Struct("=3q")
_FAILED = "view frame(s) failed"


class ViewUnavailable(RuntimeError):
    """rerun-sdk is not installed (``pip install 'palpate[live]'``)."""


def display_available() -> bool:
    """True where a window can be opened (X11, Wayland, macOS or Windows)."""
    import sys

    return sys.platform in ("darwin", "win32") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _rerun():
    try:
        import rerun as rr
    except ImportError:
        raise ViewUnavailable("the live view needs rerun-sdk: install the extra with "
                              "pip install 'palpate[live]'") from None
    return rr


class LiveView:
    """Stream frames to a rerun viewer and/or a ``.rrd`` recording, from a process of its own.

    Parameters
    ----------
    robot
        The robot config (for the shape estimator).
    spawn
        Open a viewer window (ignored, with :attr:`note` set, where there is no display).
    save
        Record to this ``.rrd`` file.
    shape_points
        Backbone points per frame.
    queue_size
        Frames the pipe should hold at least (it holds one page, about 26 frames, or
        more if asked); the viewer shows the newest and skips the rest.
    force_scale
        Arrow length per newton [m/N].
    frame_time
        Shortest time per shown frame [s] (a frame-rate cap; 0: as fast as it can).
    """

    def __init__(self, robot, *, spawn: bool = True, save: str | Path | None = None,
                 shape_points: int = 21, queue_size: int = 4, force_scale: float = 0.05,
                 rtol: float | None = None, atol: float | None = None, frame_time: float = 0.0):
        if importlib.util.find_spec("rerun") is None:
            _rerun()  # raises ViewUnavailable with the install hint
        self.note = ""
        window = bool(spawn and display_available())
        if spawn and not window:
            self.note = "no display: the viewer window is not opened"
        if save is not None:
            Path(save).parent.mkdir(parents=True, exist_ok=True)
        kw = {k: v for k, v in (("rtol", rtol), ("atol", atol)) if v is not None}
        frames_r, self._w = os.pipe()
        self._counts_r, counts_w = os.pipe()
        try:
            import fcntl

            fcntl.fcntl(self._w, fcntl.F_SETPIPE_SZ, max(4096, queue_size * _FRAME.size))
        except (ImportError, AttributeError, OSError):
            pass
        os.set_blocking(self._w, False)
        os.set_blocking(self._counts_r, False)
        # a fresh interpreter (not multiprocessing: no re-import of the caller's __main__);
        # its stderr to a file, which a chatty viewer cannot fill up like a pipe
        self._err = tempfile.TemporaryFile()
        env = dict(os.environ)  # this palpate first, however the caller found it
        here = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = here + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-c", "from palpate.live.view import _main; _main()", str(frames_r), str(counts_w)],
                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=self._err,
                pass_fds=(frames_r, counts_w), env=env)
        finally:
            os.close(frames_r)
            os.close(counts_w)
        settings = dict(robot=robot, window=window, save=None if save is None else str(save),
                        shape_points=shape_points, force_scale=force_scale, tol=kw, frame_time=frame_time)
        self._proc.stdin.write(pickle.dumps(settings))
        self._proc.stdin.close()
        self._dropped = 0
        self._counts = (0, 0, 0)
        self._buf = b""
        self._ready = False

    def _read_counts(self) -> tuple[int, int, int]:
        """The viewer's latest counters (non-blocking)."""
        while self._counts_r >= 0:
            try:
                data = os.read(self._counts_r, 64 * _COUNTS.size)
            except BlockingIOError:
                break
            if not data:
                os.close(self._counts_r)
                self._counts_r = -1
                break
            self._buf += data
            n = len(self._buf) // _COUNTS.size
            if n:
                self._counts = _COUNTS.unpack_from(self._buf, (n - 1) * _COUNTS.size)
                self._buf = self._buf[n * _COUNTS.size:]
        return self._counts

    def wait_ready(self, timeout: float = 30.0) -> bool:
        """Block until the viewer process has started (imports, sinks), at most ``timeout``
        seconds; so its start-up does not compete with the first seconds of a stream."""
        import select

        if not self._ready and self._counts_r >= 0:
            if select.select([self._counts_r], [], [], timeout)[0]:
                self._read_counts()
                self._ready = True
        return self._ready or self._counts_r < 0

    @property
    def shown(self) -> int:
        """Frames the viewer showed."""
        return self._read_counts()[0]

    @property
    def dropped(self) -> int:
        """Frames not shown: the pipe was full, or a newer frame was waiting."""
        return self._dropped + self._read_counts()[1]

    def offer(self, sample, est) -> None:
        """Send a frame if the pipe has room, else drop it (never blocks the caller)."""
        if self._w < 0:
            self._dropped += 1
            return
        try:
            os.write(self._w, _FRAME.pack(sample.t, *sample.pressures, *sample.base_wrench,
                                          *est.contact, *est.tip_wrench))
        except (BlockingIOError, BrokenPipeError):
            self._dropped += 1

    def close(self, timeout: float = 30.0) -> None:
        """Let the viewer show what is in the pipe, flush the recording and stop it."""
        w, self._w = self._w, -1
        if w >= 0:
            os.close(w)  # end of stream for the viewer
        try:
            self._proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
            self.note = (self.note + "; " if self.note else "") + "the viewer did not finish in time"
        if self._counts_r >= 0:
            os.set_blocking(self._counts_r, True)
            self._read_counts()
        self._err.seek(0)
        lines = self._err.read().decode("utf-8", "replace").strip().splitlines()
        self._err.close()
        failed = [ln for ln in lines if _FAILED in ln]
        if self._proc.returncode != 0 or failed:
            last = (failed or lines or [f"viewer exited with code {self._proc.returncode}"])[-1]
            self.note = (self.note + "; " if self.note else "") + f"view error: {last}"


def _main() -> None:
    """The viewer process: settings (pickled) on stdin, frames on fd argv[1], counters
    back on fd argv[2]; shows the newest frame waiting until the end of the stream."""
    fd, out = int(sys.argv[1]), int(sys.argv[2])
    cfg = pickle.loads(sys.stdin.buffer.read())
    shown = skipped = errors = 0
    first_error = ""

    def report(block: bool = False) -> None:
        os.set_blocking(out, block)
        try:
            os.write(out, _COUNTS.pack(shown, skipped, errors))
        except BlockingIOError:  # the parent has not read for a while: it gets the next
            pass

    rr = _rerun()
    from ..estimation.streaming import sample_estimator

    # the stage's estimator: the raw channels through the robot's set-up tables
    est = sample_estimator(cfg["robot"], shape_points=cfg["shape_points"], **cfg["tol"])
    rec = rr.RecordingStream("palpate_live")
    sinks = []
    if cfg["window"]:
        rr.spawn(connect=False, recording=rec)
        sinks.append(rr.GrpcSink())
    if cfg["save"] is not None:
        sinks.append(rr.FileSink(cfg["save"]))
    if sinks:
        rec.set_sinks(*sinks)
    report(block=True)  # ready: the parent may be waiting for this (wait_ready)
    size, frame_time = _FRAME.size, cfg["frame_time"]
    buf = b""
    last_t = None
    try:
        while True:
            data = os.read(fd, 64 * size)
            if not data:
                break
            buf += data
            n = len(buf) // size
            if n == 0:
                continue
            frame = _FRAME.unpack_from(buf, (n - 1) * size)
            skipped += n - 1
            buf = buf[n * size:]
            if last_t is not None and not frame[0] > last_t:
                skipped += 1
                report()
                continue
            last_t = frame[0]
            started = time.monotonic()
            try:
                _show(rr, rec, est, frame, cfg["force_scale"])
                shown += 1
            except Exception as err:  # noqa: BLE001 - a bad frame must not end the view
                errors += 1
                first_error = first_error or f"{type(err).__name__}: {err}"
                skipped += 1
            report()
            rest = frame_time - (time.monotonic() - started)
            if rest > 0:
                time.sleep(rest)
    finally:
        try:
            rec.flush(timeout_sec=10.0)
        except Exception:  # noqa: BLE001
            pass
        report(block=True)
        if first_error:
            print(f"{errors} {_FAILED}; first: {first_error}", file=sys.stderr)


def _show(rr, rec, est, frame: tuple, force_scale: float) -> None:
    t = frame[0]
    p, w = np.array(frame[1:4]), np.array(frame[4:10])
    c, tw = np.array(frame[10:13]), np.array(frame[13:19])
    out = est.update(t, p, w)
    rec.set_time("t", duration=float(t))
    if out.shape is not None and np.all(np.isfinite(out.shape)):
        rec.log("probe/backbone", rr.LineStrips3D([out.shape], radii=0.002))
    if np.all(np.isfinite(c)):
        rec.log("probe/contact", rr.Points3D([c], radii=0.003))
        rec.log("probe/tip_force", rr.Arrows3D(origins=[c], vectors=[tw[:3] * force_scale]))
        for k, name in enumerate(("fx", "fy", "fz")):
            rec.log(f"force/{name}", rr.Scalars(float(tw[k])))
        for k, name in enumerate(("px", "py", "pz")):
            rec.log(f"contact/{name}", rr.Scalars(float(c[k])))
    for k in range(3):
        rec.log(f"pressure/p{k + 1}", rr.Scalars(float(p[k]) / 1e3))

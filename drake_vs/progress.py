"""Progress of a counted task (planning steps) on a terminal.

A tqdm bar when tqdm is importable, else a line per 10 %; nothing at all when the stream is not
a terminal (a pipe, a file, a test's captured stderr), so logs stay clean.
"""

from __future__ import annotations

import sys


class StepProgress:
    """Call with ``(done, total)`` after each step; :meth:`close` when finished.

    Args:
        label: what is counted (``"planning"``).
        stream: where to write (default ``sys.stderr`` at construction).
        use_tqdm: None: tqdm if importable; False: the 10 % lines.
    """

    def __init__(self, label: str, stream=None, use_tqdm: bool | None = None):
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self._bar = None
        self._done = 0
        self._tenths = 0
        self._tqdm = _tqdm_class() if (self.enabled and use_tqdm is not False) else None

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        if self._tqdm is not None:
            if self._bar is None:
                self._bar = self._tqdm(total=total, desc=self.label, unit="step", file=self.stream, leave=False)
            self._bar.update(done - self._done)
            self._done = done
            return
        tenths = min(10, 10 * done // total)
        if tenths > self._tenths:
            self._tenths = tenths
            self.stream.write(f"{self.label}: {10 * tenths:3d} % ({done}/{total})\n")
            self.stream.flush()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def _tqdm_class():
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm

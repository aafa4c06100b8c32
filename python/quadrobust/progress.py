"""Progress bars for long commands (sweeps, ``reproduce``), on tqdm when it is there.

One rule decides whether a bar is shown when the caller does not say
(:func:`progress_default`): **on when a person is watching**, i.e. stderr is a
terminal or the code runs in a Jupyter kernel; off when stderr is a file, a pipe
or captured (batch jobs, CI, pytest), so logs do not fill with carriage returns.
``enabled=True`` / ``False`` overrides it.

:func:`progress_bar` uses ``tqdm.auto`` (a widget in notebooks, text in a terminal)
and falls back to the text bar when the notebook has no ipywidgets; without tqdm
it hands back a counter that draws nothing, so callers never need an ``if``::

    with progress_bar(len(jobs), "reproduce") as bar:
        for job in jobs:
            run(job)
            bar.update(1)
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from typing import Iterator

__all__ = ["progress_bar", "progress_default", "Progress"]


def _in_notebook() -> bool:
    shell = sys.modules.get("IPython")
    if shell is None:
        return False
    try:
        ip = shell.get_ipython()
    except Exception:  # an IPython too old or half-imported: no notebook to draw in
        return False
    return ip is not None and hasattr(ip, "kernel")


def progress_default() -> bool:
    """Whether a bar is shown when the caller passes ``enabled=None``.

    Returns
    -------
    bool
        True if ``sys.stderr`` is a terminal or the code runs in a Jupyter kernel.
    """
    stream = sys.stderr
    try:
        tty = stream is not None and stream.isatty()
    except (AttributeError, ValueError):  # closed or replaced stream
        tty = False
    return tty or _in_notebook()


class Progress:
    """What :func:`progress_bar` yields: a count of finished work, drawn if enabled.

    Attributes
    ----------
    n : int
        Units done so far.
    total : int
        Units expected.
    enabled : bool
        Whether a bar is drawn.
    """

    def __init__(self, total: int, bar=None):
        self.n = 0
        self.total = int(total)
        self._bar = bar
        self.enabled = bar is not None

    def update(self, n: int = 1) -> None:
        """Count ``n`` more units as done (and redraw the bar).

        Parameters
        ----------
        n : int
            Units finished since the last call.
        """
        self.n += n
        if self._bar is not None:
            self._bar.update(n)

    def set_description(self, desc: str) -> None:
        """Change the label in front of the bar (e.g. the stage now running); no-op if hidden.

        Parameters
        ----------
        desc : str
        """
        if self._bar is not None:
            self._bar.set_description(desc, refresh=True)

    def set_postfix_str(self, text: str) -> None:
        """Show ``text`` after the bar (e.g. the run that just finished); no-op if hidden.

        Parameters
        ----------
        text : str
        """
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=False)

    def close(self) -> None:
        """Finish the bar; later updates only count."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def _make_tqdm(total: int, desc: str, unit: str):
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    try:
        return tqdm(total=total, desc=desc, unit=unit, dynamic_ncols=True)
    except ImportError:
        # tqdm.notebook without ipywidgets ("IProgress not found"): text bar instead
        from tqdm.std import tqdm as text_tqdm
        return text_tqdm(total=total, desc=desc, unit=unit, dynamic_ncols=True)


@contextmanager
def progress_bar(total: int, desc: str, enabled: bool | None = None,
                 unit: str = "run") -> Iterator[Progress]:
    """A progress bar for ``total`` units of work, closed on exit (also on Ctrl-C).

    Parameters
    ----------
    total : int
        Units of work expected (runs, tables, figures).
    desc : str
        Label in front of the bar.
    enabled : bool, optional
        Draw the bar; default :func:`progress_default` (terminal or notebook).
        Without tqdm installed nothing is drawn either way.
    unit : str
        Name of one unit, shown in the rate ("run/s").

    Yields
    ------
    Progress
        Call ``update(n)`` as work finishes; ``n`` counts it even when hidden.
    """
    if enabled is None:
        enabled = progress_default()
    progress = Progress(total, _make_tqdm(total, desc, unit) if enabled else None)
    try:
        yield progress
    finally:
        progress.close()

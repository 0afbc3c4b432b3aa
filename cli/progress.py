"""The one progress bar of pmcam's commands: on standard error, hidden with ``-q`` or
when standard error is not a terminal (batch jobs)."""

import contextlib
import sys

import click


@contextlib.contextmanager
def progress_bar(ctx, label: str, length: int, show_stage: bool = False, grow: bool = False):
    """A bar of ``length`` steps; yields ``update(done, stage=None)``, which moves it to
    ``done`` steps (never back). With ``grow`` the length is an estimate that grows when the
    work does (a search whose extent it finds as it goes)."""
    quiet = (ctx.obj or {}).get("quiet") or not sys.stderr.isatty()
    with click.progressbar(length=length, label=label, file=sys.stderr, hidden=quiet,
                           item_show_func=(lambda stage: stage) if show_stage else None) as bar:
        def update(done, stage=None):
            if grow and done >= bar.length:
                bar.length = int(done * 1.5) + 1
            bar.update(max(0, int(done) - bar.pos), stage)
        yield update

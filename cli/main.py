"""The ``pmcam`` command group: logging, error mapping and the commands.

Exit status (docs/formats.md): 0 done; 1 refused on the merits; 2 unusable input or
usage; 3 an internal error of pmcam (a bug: run with --debug for the traceback).
"""

import logging
import sys

import click

from pmcam import __version__

COMMANDS = {"batch": "pmcam_cli.batch", "check": "pmcam_cli.check", "convert": "pmcam_cli.convert",
            "export": "pmcam_cli.export", "inspect": "pmcam_cli.inspect",
            "plan": "pmcam_cli.plan", "setup": "pmcam_cli.setup", "workspace": "pmcam_cli.workspace"}


class LazyGroup(click.Group):
    """Commands import their modules (numpy, scipy, numba) only when run, so that
    ``pmcam --help`` stays quick."""

    def parse_args(self, ctx, args):
        ctx.meta["pmcam.argv"] = list(args)       # the command line as given, for logs
        return super().parse_args(ctx, args)

    def list_commands(self, ctx):
        return sorted(COMMANDS)

    def get_command(self, ctx, name):
        if name not in COMMANDS:
            return None
        import importlib
        return importlib.import_module(COMMANDS[name]).command

    def invoke(self, ctx):
        from pmcam.errors import PmcamError
        try:
            return super().invoke(ctx)
        except (click.exceptions.Exit, click.ClickException, click.Abort):
            raise
        except BrokenPipeError:          # (output piped into `head`: the reader left, no error of ours)
            import os
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            ctx.exit(1)
        except Exception as exc:  # noqa: BLE001 - no traceback reaches a user without --debug
            if ctx.obj and ctx.obj.get("debug"):
                raise
            status, word = exit_status(exc)
            text = f"{exc}" if isinstance(exc, PmcamError) else (
                f"{type(exc).__name__}: {exc} (run with --debug for the traceback)")
            click.echo(f"pmcam: {word}: {text}", err=True)
            ctx.exit(status)


def exit_status(exc: BaseException) -> tuple[int, str]:
    """The exit status and the word the message starts with for an exception: the first
    entry of EXIT_STATUS whose class it is an instance of."""
    from pmcam.errors import InputError, PmcamError, RefusedError
    table = ((InputError, 2, "error"), (RefusedError, 1, "refused"), (PmcamError, 1, "error"),
             (Exception, 3, "internal error"))
    return next((status, word) for cls, status, word in table if isinstance(exc, cls))


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="pmcam")
@click.option("--debug", is_flag=True, help="Show Python tracebacks on errors.")
@click.option("-v", "--verbose", count=True, help="More log output (repeatable).")
@click.option("-q", "--quiet", is_flag=True, help="Only errors.")
@click.pass_context
def cli(ctx, debug, verbose, quiet):
    """pmcam: trajectory planning for the 7-actuator redundant parallel manipulator."""
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug
    ctx.obj["quiet"] = quiet
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logging.basicConfig(level=level, format="pmcam: %(levelname)s: %(message)s", stream=sys.stderr)

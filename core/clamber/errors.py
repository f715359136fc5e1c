"""Errors that the command line turns into a one-line message and exit status 2.

Every error a user can cause with an input file, a config key or a value is an
:class:`InputError`. Its message names the file, field or value at fault and
fits on one line; the CLI prints ``clamber: error: <message>`` and exits 2.
"""
from __future__ import annotations


class ClamberError(Exception):
    """Base class of every error clamber raises on purpose."""


class InputError(ClamberError, ValueError):
    """Bad input or configuration: reported in one line, exit status 2.

    Parameters
    ----------
    message
        What is wrong, naming the file, field or value at fault.
    source
        Optional file (or config key) the error is about; prefixed to the message.
    """

    def __init__(self, message: str, source: str | None = None) -> None:
        text = f"{source}: {message}" if source else message
        super().__init__(" ".join(text.split()))
        self.source = source


class ModelFileError(InputError):
    """A learned-model file that is missing, corrupt, or for another robot/category."""

"""The one exception type users see.

Anything wrong with what a user gave us (an env id, a file, a shape, a NaN) is
raised as :class:`UserError` with a one-line message naming the problem. The
command line prints it as ``acganirl: error: <message>`` and exits with code 2,
without a traceback.
"""


class UserError(Exception):
    """Bad input: the message names what is wrong, in one line."""


class NonFiniteLoss(UserError):
    """A loss became NaN or infinite; the run stops and keeps its last good checkpoint."""

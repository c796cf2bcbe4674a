"""The one base of the errors a user's input or files cause: a command reports any of them as
one line naming the item and the reason (`guard.run_command`), never as a traceback. Each module
keeps its own subclass (an outline, a plan file, a checkpoint ...), also a ValueError or
RuntimeError as before, so that callers catching those still do."""


class UserError(Exception):
    """Something about the user's input or files; the message names the item and the reason."""


class UsageError(UserError, ValueError):
    """A request that cannot be carried out as given (the message names the item and the reason)."""

"""The one exception type for bad user input.

Anything a user can get wrong (a malformed maze file, an unknown spec, a bad hyperparameter)
raises `InputError` with a message that names the file or flag and the problem. The CLIs turn
it into exit code 2 and a single `error: <message>` line, with no traceback.
"""


class InputError(ValueError):
    """Bad user input; the message is shown to the user as `error: <message>`."""

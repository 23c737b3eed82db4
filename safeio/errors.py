"""The one exception type for bad user input.

Anything a user can get wrong (a malformed maze file, an unknown spec, a bad hyperparameter)
raises `InputError` with a message that names the file or flag and the problem. The CLIs turn
it into exit code 2 and a single `error: <message>` line, with no traceback.
"""


class InputError(ValueError):
    """Bad user input; the message is shown to the user as `error: <message>`."""


def did_you_mean(word: object, choices) -> str:
    """`" (did you mean 'alpha'?)"` for the closest of `choices` to an unknown `word` (difflib's
    ratio at least 0.6, as `get_close_matches`), else `""`: what an unknown name's error adds."""
    import difflib  # only on the error path

    close = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""

"""The one exception a user sees: bad input, reported with a message and exit code 2."""


class MorphevoError(ValueError):
    """Bad input from a person (a file, an option, a setting).

    The CLI prints its message as ``error: ...`` and exits with code 2, never a traceback.
    """


class EvaluationError(RuntimeError):
    """A simulation that failed: diverging physics or a brain state that blew up.

    Evaluations catch it and record fitness 0 with the message as the reason; it never ends a run.
    """

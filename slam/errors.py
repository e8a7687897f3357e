"""The one exception type that the command line reports as a single line with exit code 2."""


class SlamError(Exception):
    """Bad input or a failed precondition, phrased for the user: names the file, topic or field."""


def is_interrupt(exc: BaseException) -> bool:
    """A Ctrl-C, also where a compiled function turned it into another error (numba raises a
    SystemError whose cause is the KeyboardInterrupt)."""
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, KeyboardInterrupt):
            return True
        seen.add(id(current))
        # the context of `raise ... from None` is suppressed: an exit the handler chose, not a
        # Ctrl-C still on its way
        hidden = current.__suppress_context__ and current.__cause__ is None
        current = current.__cause__ or (None if hidden else current.__context__)
    return False

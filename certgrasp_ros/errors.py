"""One exception type for user mistakes, so every entry point can turn them into one line."""


class InputError(ValueError):
    """Bad input from a user (file, argument, parameter). Reported as one line, exit code 2."""


class NotCertifiedError(RuntimeError):
    """A request was valid but no certified result exists. Reported as one line, exit code 1."""

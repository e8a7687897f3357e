"""The one exception type that the command line reports as a single line with exit code 2."""


class SlamError(Exception):
    """Bad input or a failed precondition, phrased for the user: names the file, topic or field."""

"""The one exception type for bad user input (unknown names, out-of-range values, corrupt files)."""


class LsrlError(ValueError):
    """A mistake in what the user asked for; the message says what to do instead.

    The CLI prints these as one line; library callers can catch them as ValueError.
    """

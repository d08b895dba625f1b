"""Errors a user can cause. The CLI prints their message as one line and exits with code 2."""


class BlindError(Exception):
    """Bad input or an impossible request: the message says the file, the field and what was expected."""


class RoadmapError(BlindError):
    """A roadmap file or graph that cannot be used; one line naming the file and what is wrong."""

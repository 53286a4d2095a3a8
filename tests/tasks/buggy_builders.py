"""Builders with a bug (not a config error), for the error-reporting tests."""


def od_with_a_bug(A, attractor, max_speed=None):
    """Fails the way a programming error does: a KeyError, not a bad value."""
    return {}["no such key"]

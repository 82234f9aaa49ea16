"""Messages for unknown names: one "did you mean" rule for law names, file keys and case names.

Every front end that rejects a name (a law in ``--laws``, a key in a case file or sweep spec, a
built-in case) words it the same way, with the nearest valid name suggested and the valid ones
listed, through :func:`unknown_name_message`.
"""

from __future__ import annotations

import difflib

__all__ = ["closest_name", "unknown_name_message"]

#: Similarity (``difflib`` ratio, case-insensitive) a valid name needs to be suggested.
SUGGESTION_CUTOFF = 0.6


def closest_name(name, valid):
    """The valid name nearest to ``name``, or ``None`` if none is close enough.

    Parameters
    ----------
    name : str
        The name the user gave.
    valid : iterable of str
        The names that are accepted.

    Returns
    -------
    str or None
        The nearest valid name by ``difflib`` similarity, compared case-insensitively (so
        ``qt`` finds ``qT``), if its ratio is at least :data:`SUGGESTION_CUTOFF`.

    Examples
    --------
    >>> closest_name("qt", ["q0", "qT", "w0"])
    'qT'
    >>> closest_name("spin", ["duration"]) is None
    True
    """
    valid = list(valid)
    by_lower = {}
    for v in valid:
        by_lower.setdefault(str(v).lower(), v)
    close = difflib.get_close_matches(str(name).lower(), list(by_lower), n=1,
                                      cutoff=SUGGESTION_CUTOFF)
    return by_lower[close[0]] if close else None


def unknown_name_message(name, valid, what="name") -> str:
    """``"unknown law 'lagrang'; did you mean 'lagrange'? (valid: lagrange, osculating)"``.

    Parameters
    ----------
    name : str
        The rejected name.
    valid : iterable of str
        The accepted names, listed in the order given.
    what : str
        What kind of name it is ("law", "key", "parameter").

    Returns
    -------
    str
        One line: the rejected name, the nearest valid one (when one is close) and all of them.
    """
    valid = [str(v) for v in valid]
    close = closest_name(name, valid)
    hint = f"; did you mean {close!r}?" if close is not None else ""
    return f"unknown {what} {str(name)!r}{hint} (valid: {', '.join(valid)})"

"""NumPy when it is there, nested lists when it is not."""

try:
    import numpy
except ImportError:  # never required
    numpy = None


def have_numpy():
    return numpy is not None


def matrix(rows):
    """A float ndarray of JSON rows (null -> nan) with NumPy, else the rows as they came.
    None stays None."""
    if rows is None:
        return None
    if numpy is None:
        return rows
    return numpy.array([[numpy.nan if v is None else v for v in row] for row in rows],
                       dtype=float)


def plain(value):
    """value with NumPy arrays and scalars (anything with tolist) made JSON-ready, through
    lists, tuples and dicts."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


def vector(value, name):
    """A list of numbers from a sequence or array; TypeError naming the field otherwise."""
    value = plain(value)
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        raise TypeError("{} must be a sequence of numbers (one per name), not a single "
                        "number; write [{}]".format(name, value))
    if not isinstance(value, list):
        raise TypeError("{} must be a sequence of numbers, not {}".format(
            name, type(value).__name__))
    return value


def rows(value, name):
    """A list of rows (lists) from a 2-D array or a sequence of sequences."""
    value = plain(value)
    if not isinstance(value, list):
        raise TypeError("{} must be a sequence of rows, not {}".format(
            name, type(value).__name__))
    return [vector(r, "{}[{}]".format(name, i)) for i, r in enumerate(value)]

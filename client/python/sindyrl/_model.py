"""A fitted model as the daemon serves it (GET .../model), and PySINDy's print()."""

import math

from ._arrays import matrix

_DEFAULT_PRECISION = 3  # the daemon's equations are PySINDy's lines at precision 3


def _term_rhs(row, features, precision):
    """PySINDy's equations(precision) for one row: a term is dropped when its coefficient
    rounds to zero (NumPy's round, half to even, as Python's), printed "% .Nf name" (a space
    in the sign's place for a positive number), joined by " + "; " 0.000" when none is left."""
    scale = 10.0 ** precision
    terms = []
    for c, name in zip(row, features):
        c = float("nan") if c is None else float(c)
        if math.isfinite(c) and round(c * scale) == 0:
            continue
        terms.append("{} {}".format("% .*f" % (precision, c), name))
    return " + ".join(terms) if terms else "% .*f" % (precision, 0.0)


def _discrete_name(feature, variables):
    # PySINDy's discrete lines carry [k] on every variable of a feature; "1" stays 1.
    out = []
    for factor in feature.split(" "):
        base, caret, power = factor.partition("^")
        out.append(base + "[k]" + caret + power if base in variables else factor)
    return " ".join(out)


class Ensemble:
    """The ensemble's uncertainty of a model (contract: "Additions", model.ensemble).

    ``coefficients_std`` and ``inclusion_probability`` have the layout of the model's
    coefficients (NumPy arrays when NumPy is there, nested lists otherwise);
    ``members`` is a list of such matrices with ``?members=true``, else None.
    """

    def __init__(self, doc, members=None):
        self.raw = doc
        self.n_models = doc.get("n_models")
        self.aggregate = doc.get("aggregate")
        self.coefficients_std = matrix(doc.get("coefficients_std"))
        self.inclusion_probability = matrix(doc.get("inclusion_probability"))
        if members is None:
            members = doc.get("members")
        self.members = None if members is None else [matrix(m) for m in members]

    def __repr__(self):
        return "<Ensemble {} models, {}{}>".format(
            self.n_models, self.aggregate, ", members" if self.members is not None else "")


class Model:
    """One fitted model: ``version``, ``kind``, ``state_names``, ``action_names``,
    ``features``, ``coefficients`` (coefficients[i][j] multiplies features[j] in the
    derivative of state i; a float ndarray with NumPy, nested lists without), ``equations``
    (the daemon's lines, PySINDy's print() at precision 3), ``fit`` (its statistics),
    ``ensemble`` (an Ensemble, or None) and ``raw`` (the JSON document).

    An nn model has no features, coefficients or equations (None; ``note`` says why and
    ``network`` describes it); a dqn session's report has ``agent`` instead.
    """

    def __init__(self, doc):
        if not isinstance(doc, dict):
            raise TypeError("a model document is a JSON object, not {}".format(
                type(doc).__name__))
        self.raw = doc
        self.version = doc.get("version")
        self.kind = doc.get("kind")
        self.state_names = doc.get("state_names")
        self.action_names = doc.get("action_names")
        self.features = doc.get("features")
        self.coefficients = matrix(doc.get("coefficients"))
        self.equations = doc.get("equations")
        self.fit = doc.get("fit")
        self.note = doc.get("note")
        self.network = doc.get("network")
        self.agent = doc.get("agent")
        ensemble = doc.get("ensemble")
        self.ensemble = None if ensemble is None else Ensemble(ensemble, doc.get("members"))

    @property
    def discrete(self):
        """Whether the equations are a map x[k+1] = f(x[k], u[k]) (model.derivative
        discrete) rather than x' = f(x, u)."""
        return bool(self.equations) and "[k+1] = " in self.equations[0]

    def coefficient(self, state, feature):
        """The coefficient of ``feature`` in the equation of ``state`` (names as served)."""
        if self.features is None:
            raise ValueError("model.kind {} has no coefficients".format(self.kind))
        i = self.state_names.index(state)
        j = self.features.index(feature)
        return float(self.coefficients[i][j])

    def print(self, lhs=None, precision=_DEFAULT_PRECISION, **kwargs):
        """Write the equations as PySINDy's ``model.print()`` does, one line per state:
        ``(name)' = rhs``, or ``lhs[i] + " = " + rhs``; extra keyword arguments (``file``)
        go to the built-in print. At precision 3 the lines are the daemon's, character for
        character; at another precision they are formatted here from the coefficients by
        the same rule."""
        if self.equations is None:
            print("(no equations: {})".format(self.note or "this model has none"), **kwargs)
            return
        for line in self.lines(lhs, precision):
            print(line, **kwargs)

    def lines(self, lhs=None, precision=_DEFAULT_PRECISION):
        """The lines print() writes, as a list of strings."""
        if self.equations is None:
            return []
        if lhs is not None and len(lhs) != len(self.equations):
            raise ValueError("lhs has {} names; this model has {} equations".format(
                len(lhs), len(self.equations)))
        out = []
        for i, line in enumerate(self.equations):
            head = "({}){}".format(self.state_names[i], "[k+1] = " if self.discrete else "' = ")
            if precision == _DEFAULT_PRECISION and line.startswith(head):
                rhs = line[len(head):]
            else:
                rhs = self._rhs(i, precision)
            out.append((lhs[i] + " = " if lhs is not None else head) + rhs)
        return out

    def _rhs(self, i, precision):
        if not isinstance(precision, int) or isinstance(precision, bool) or precision < 0:
            raise ValueError("precision must be an integer >= 0, not {!r}".format(precision))
        features = self.features
        if self.discrete:
            variables = set(self.state_names or []) | set(self.action_names or [])
            features = [_discrete_name(f, variables) for f in features]
        return _term_rhs(list(self.coefficients[i]), features, precision)

    def __repr__(self):
        return "<Model version {} kind {}{}>".format(
            self.version, self.kind, " (ensemble)" if self.ensemble is not None else "")

    def __str__(self):
        return "\n".join(self.lines()) if self.equations is not None else repr(self)


class ModelHistory(list):
    """The session's earlier models, oldest first (a list of Model); ``limit`` is the
    session's history_limit."""

    def __init__(self, models, limit):
        super().__init__(models)
        self.limit = limit


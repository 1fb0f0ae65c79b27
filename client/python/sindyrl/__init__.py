"""sindyrl: a Python client for sindyrld, the sparse-dynamics (SINDy) planning service.

    import sindyrl
    with sindyrl.Client() as client:          # starts a sindyrld of its own; or Client(url)
        session = client.create_session(config)
        session.push(x, u, x_next)
        action = session.act(x).u
        session.model().print()               # PySINDy's model.print() lines

Standard library only; NumPy is used when it is installed (model coefficients and predicted
states are then float arrays), never required.
"""

from ._client import Client, Reply, Session
from ._daemon import EmbeddedDaemon, find_binary
from ._errors import ApiError, ConnectionFailed, DaemonError, SindyrlError
from ._model import Ensemble, Model, ModelHistory

__version__ = "0.1.0"

# Tracebacks and reprs name the public path (sindyrl.ApiError), not the private module.
for _cls in (ApiError, Client, ConnectionFailed, DaemonError, EmbeddedDaemon, Ensemble, Model,
             ModelHistory, Reply, Session, SindyrlError):
    _cls.__module__ = __name__
del _cls

__all__ = [
    "ApiError",
    "Client",
    "ConnectionFailed",
    "DaemonError",
    "EmbeddedDaemon",
    "Ensemble",
    "Model",
    "ModelHistory",
    "Reply",
    "Session",
    "SindyrlError",
    "find_binary",
]

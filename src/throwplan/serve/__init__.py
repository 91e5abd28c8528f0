"""The planning service for robot cells: ``throwplan serve`` and its Python client.

FastAPI and uvicorn come with the ``serve`` extra; the client needs only the standard
library.
"""

from throwplan.serve.app import ServeConfig, check_address, create_app, serve
from throwplan.serve.client import PlanClient, ServiceError

__all__ = ["PlanClient", "ServeConfig", "ServiceError", "check_address", "create_app", "serve"]

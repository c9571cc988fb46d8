# a model for tests/test_fast_docs.py (executed there under a module name of its own)
from pydantic import BaseModel, ConfigDict


class Probe(BaseModel):
    model_config = ConfigDict(use_attribute_docstrings=True)

    size: float = 1.0
    """The size, in metres."""

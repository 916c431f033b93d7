"""Observation encoders (thesis §4.1, facts §7): usable as observation transforms.

* :class:`OrderDependentGrid` (OD, 6 channels) and :class:`OrderIndependentGrid` (OI, 14 channels):
  numpy arrays ``[C, W+1, H+1]`` in lattice index space (one guard column and row, as the thesis code).
* :class:`~drystone.encoders.graph.GraphEncoder`: the heterogeneous graph of thesis §4.1.1 as a
  ``torch_geometric`` ``HeteroData`` (needs the ``graph`` extra: torch and torch-geometric).
* :data:`~drystone.encoders.registry.ENCODERS`: grid encoder name → factory; :func:`register_encoder`
  adds one that environments (``EnvConfig(encoder=NAME)``) and training runs (``--set encoder=NAME``)
  can then select (docs/algorithms.md, "Add your own encoder").

The grid encoders import no torch; the graph encoder imports it when it is first used.
"""

from drystone.encoders.grid import OrderDependentGrid, OrderIndependentGrid, grid_encoder
from drystone.encoders.registry import ENCODERS, encoder_names, register_encoder, unregister_encoder

__all__ = ["ENCODERS", "OrderDependentGrid", "OrderIndependentGrid", "encoder_names", "grid_encoder",
           "register_encoder", "unregister_encoder"]


def __getattr__(name: str) -> object:
    if name == "GraphEncoder":
        from drystone.encoders.graph import GraphEncoder

        return GraphEncoder
    raise AttributeError(name)

"""Small layer builders shared by the FSD modules (no registry)."""
from typing import Optional, Sequence

from torch import nn

ACTIVATIONS = {'gelu': nn.GELU, 'relu': lambda: nn.ReLU(inplace=True)}


def linear_blocks(dims: Sequence[int], act: str = 'gelu', norm_eps: float = 1e-5,
                  dropout: float = 0.0, out: Optional[int] = None) -> nn.Sequential:
    """``Linear (no bias) → LayerNorm → act [→ Dropout]`` for each consecutive pair of
    ``dims``, then, with ``out``, a last ``Linear(dims[-1], out)`` with bias."""
    layers = []
    for a, b in zip(dims[:-1], dims[1:]):
        layers += [nn.Linear(a, b, bias=False), nn.LayerNorm(b, eps=norm_eps),
                   ACTIVATIONS[act]()]
        if dropout:
            layers.append(nn.Dropout(dropout))
    if out is not None:
        layers.append(nn.Linear(dims[-1], out))
    return nn.Sequential(*layers)

"""What the PyTorch comparison scripts share: sisl_nets' MLP (Linear layers, ReLU or LeakyReLU 0.2 between)."""
from torch import nn


def mlp(i, hidden, o, leaky=False):
    """ReLU between layers, as sisl's RL networks (π_h, Q, π_imp, the encoder's head); `leaky`:
    LeakyReLU(0.2), as its skill networks."""
    layers, d = [], i
    for h in hidden:
        layers += [nn.Linear(d, h), nn.LeakyReLU(0.2) if leaky else nn.ReLU()]
        d = h
    layers.append(nn.Linear(d, o))
    return nn.Sequential(*layers)

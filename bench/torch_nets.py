"""What the PyTorch comparison scripts share: sisl_nets' MLP (Linear layers, LeakyReLU 0.2 between)."""
from torch import nn


def mlp(i, hidden, o):
    layers, d = [], i
    for h in hidden:
        layers += [nn.Linear(d, h), nn.LeakyReLU(0.2)]
        d = h
    layers.append(nn.Linear(d, o))
    return nn.Sequential(*layers)

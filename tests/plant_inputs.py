"""Random plant inputs for the tests that compare two ways of stepping the plant."""
import random


def hopping_inputs(hover_speed: float, seed: int, steps: int):
    """``steps`` (rotor command, disturbance) pairs about hover: from 5 cm up, the vehicle hops
    off the ground and back, so the ground-contact branch runs too."""
    rng = random.Random(seed)
    for _ in range(steps):
        cmd = tuple(hover_speed * rng.uniform(0.6, 1.3) for _ in range(4))
        dist = (rng.gauss(0, 1e-3), rng.gauss(0, 1e-3), rng.gauss(0, 1e-3), rng.gauss(0, 0.01))
        yield cmd, dist

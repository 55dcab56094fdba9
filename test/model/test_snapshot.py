"""model/snapshot.py: copies share nothing mutable with the live object, and a snapshot restores
the same future (a random generator included) as often as it is restored.
"""

from dataclasses import dataclass, field

import numpy as np

from compressor_vib_ros.model import snapshot


@dataclass
class _State:
    x: np.ndarray = field(default_factory=lambda: np.zeros(3))
    n: int = 0


class _Thing:
    FIELDS = ('state', 'rng', 'history', 'drive')

    def __init__(self):
        self.state, self.rng = _State(), np.random.default_rng(7)
        self.history: list[np.ndarray] = [np.ones(2)]
        self.drive = (0.0, 60.0)

    def run(self) -> np.ndarray:
        draw = self.rng.standard_normal(4)
        self.state.x += draw[:3]
        self.state.n += 1
        self.history[0][0] += draw[3]
        self.history.append(draw)
        return draw


def test_a_snapshot_restores_the_same_future_every_time():
    thing = _Thing()
    thing.run()
    saved = snapshot.capture(thing, _Thing.FIELDS)
    first = [thing.run() for _ in range(3)]
    end = (thing.state.x.copy(), thing.state.n, thing.history[0].copy(), len(thing.history))
    for _ in range(2):
        snapshot.restore(thing, saved)
        assert thing.state.n == 1 and len(thing.history) == 2
        again = [thing.run() for _ in range(3)]
        assert all(np.array_equal(a, b) for a, b in zip(first, again))
        assert np.array_equal(thing.state.x, end[0]) and thing.state.n == end[1]
        assert np.array_equal(thing.history[0], end[2]) and len(thing.history) == end[3]


def test_copies_share_no_array_with_the_original():
    thing = _Thing()
    saved = snapshot.capture(thing, _Thing.FIELDS)
    thing.state.x[0] = 5.0
    thing.history[0][1] = 9.0
    assert saved['state'].x[0] == 0.0 and saved['history'][0][1] == 1.0
    assert saved['drive'] is thing.drive  # immutable: kept, not copied

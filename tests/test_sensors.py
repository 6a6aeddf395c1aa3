"""The F/T sensors' noise: white, seeded, a pure function of the tick."""

import numpy as np

from bfc_drake.robot.humanoid import HUMANOID, make_controller_plant
from bfc_drake.systems.sensors import NOISE_BLOCK, ForceTorqueSensors, tick_noise


def _sensors(period=1e-3, seed=3):
    plant = make_controller_plant()
    return ForceTorqueSensors(plant, HUMANOID.specs(["RF", "LF"]), period, force_std=2.0,
                              torque_std=0.5, seed=seed)


def test_noise_is_the_ticks_own_draw_in_any_order_and_across_blocks():
    sensors = _sensors()
    context = sensors.CreateDefaultContext()  # the memo of blocks
    std = np.array(([2.0] * 3 + [0.5] * 3) * 2)
    ticks = [0, 1, NOISE_BLOCK - 1, NOISE_BLOCK, 3 * NOISE_BLOCK + 7, 5, 3 * NOISE_BLOCK + 7, 2]
    for tick in ticks:
        expected = tick_noise(3, tick, 12) * std
        np.testing.assert_array_equal(sensors.noise(tick * 1e-3, context), expected)
        np.testing.assert_array_equal(sensors.noise(tick * 1e-3), expected)  # without the memo
    # Each tick's draw is its own generator's: not a stream shared between ticks.
    assert not np.allclose(tick_noise(3, 1, 12), tick_noise(3, 2, 12))
    np.testing.assert_array_equal(tick_noise(3, 7, 12), np.random.default_rng([3, 7]).standard_normal(12))


def test_noise_follows_the_seed_and_the_period():
    a, b = _sensors(seed=3), _sensors(seed=4)
    assert not np.allclose(a.noise(0.010), b.noise(0.010))
    slow = _sensors(period=5e-3)
    np.testing.assert_array_equal(slow.noise(0.010), a.noise(0.002))  # tick 2 of each

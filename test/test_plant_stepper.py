"""The plant's stepping without ROS: pipelined = sequential, re-sends, watchdog, stops,
realtime on the wall clock."""

from __future__ import annotations

import numpy as np
import pytest

from oossim_ros.blocks.robot.arm.plant import ArmPlant
from oossim_ros.blocks.robot.carrier import CarrierPlant
from oossim_ros.blocks.robot.command_path import RobotCommandPath
from oossim_ros.runner.plant_stepper import PlantStepper, StepperConfig
from oossim_ros.blocks.robot.pushes import PushSchedule
from oossim_ros.blocks.robot.safety import SafetyLimits

T = 1e-3
LIMITS = SafetyLimits(max_speed=0.5, max_angular_speed=1.0, max_acceleration=5.0,
                      max_angular_acceleration=10.0, max_contact_force=2000.0,
                      stop_deceleration=0.5, stop_angular_deceleration=1.0)
TWIST0 = np.array([0.05, 0, 0, 0, 0, 0])


class Sink:
    """Records what the stepper asks for; the loop's answer is computed from each state."""

    def __init__(self):
        self.stepper: PlantStepper | None = None
        self.states: list[tuple[int, np.ndarray]] = []
        self.resent: list[int] = []
        self.done: list[int] = []
        self.status: list[tuple[int, str | None]] = []
        self.logs: list[tuple[str, str]] = []

    def publish_state(self, k):
        pos, quat = self.stepper.plant.tcp_pose()
        self.states.append((k, np.concatenate((pos, quat, self.stepper.plant.tcp_twist()))))

    def resend(self, k):
        self.resent.append(k)

    def before_advance(self, k):
        pass

    def step_done(self, k):
        self.done.append(k)

    def status_changed(self, k):
        self.status.append((k, self.stepper.stop_cause))

    def log(self, level, text):
        self.logs.append((level, text))


def loop_command(state: np.ndarray) -> np.ndarray:
    """A stand-in for the loop: a command that depends on the state it answers."""
    return TWIST0 + np.array([-0.4 * (state[0] - 1.35), 0.01, 0, 0, 0, 0.02 * state[1]])


def make(plant, depth=0, steps=60, timing='lockstep', **cfg):
    sink = Sink()
    s = PlantStepper(plant, RobotCommandPath(plant, LIMITS),
                     PushSchedule([0.01, 0.02, 5, 0, 0, 0, 0, 0]),
                     StepperConfig(T, steps, timing, depth, **cfg), sink,
                     initial_command=TWIST0)
    sink.stepper = s
    return s, sink


def carrier(latency=3):
    p = CarrierPlant.from_params(control_period=T, latency_periods=latency)
    p.set_velocity(TWIST0)
    return p


def arm():
    p = ArmPlant.from_params(control_period=T)
    p.set_velocity(TWIST0)
    return p


def run_lockstep(stepper, sink, order_seed=None):
    """Answer every published state with its loop command; with ``order_seed`` the
    answers come late and in bursts (as a pipelined loop delivers them), never out of
    stamp order."""
    rng = np.random.default_rng(order_seed)
    now = 0.0
    stepper.start(now)
    answered = 0
    while not stepper.finished:
        pending = [st for k, st in sink.states[answered:]]
        if not pending:
            raise AssertionError('the stepper waits for nothing')
        n = 1 if order_seed is None else int(rng.integers(1, len(pending) + 1))
        for st in pending[:n]:
            now += 1e-4
            stepper.on_command(answered * stepper.period_ns, loop_command(st), now)
            answered += 1
            assert stepper.k - stepper.c <= stepper.depth
    return sink.states


@pytest.mark.parametrize('make_plant, depth', [(carrier, 3), (carrier, 1), (arm, 3)])
def test_pipelined_lockstep_gives_the_sequential_states(make_plant, depth):
    seq, s_seq = make(make_plant(), 0)
    pip, s_pip = make(make_plant(), depth)
    a = run_lockstep(seq, s_seq)
    b = run_lockstep(pip, s_pip, order_seed=1)
    assert [k for k, _ in a] == [k for k, _ in b] == list(range(61))
    for (_, x), (_, y) in zip(a, b):
        assert np.array_equal(x, y)           # bit for bit
    assert s_seq.done == s_pip.done == list(range(1, 61))
    assert seq.counters == pip.counters


def test_pipeline_runs_ahead_by_its_depth_only():
    s, sink = make(carrier(3), 2)
    s.start(0.0)
    assert [k for k, _ in sink.states] == [0, 1, 2]     # state 3 needs command 0
    s.on_command(0, TWIST0, 0.001)
    assert s.k == 3 and s.c == 1


def test_depth_beyond_the_plant_latency_is_refused():
    with pytest.raises(ValueError, match='pipeline_depth=4 must be in \\[0, 3\\]'):
        make(carrier(3), 4)


def test_a_command_missing_is_re_requested_then_replaced_by_the_held_one():
    s, sink = make(carrier(0), 0, lockstep_timeout=0.2, lockstep_max_retries=2)
    s.start(0.0)
    s.on_command(0, TWIST0, 0.01)
    for t in (0.1, 0.25, 0.3, 0.46, 0.5, 0.67):
        s.on_tick(t)
    assert sink.resent == [1, 1]
    assert s.counters['lockstep_retries'] == 2 and s.counters['lockstep_misses'] == 1
    assert s.c == 2 and s.k == 2
    assert np.array_equal(s.held, TWIST0)


def test_stale_and_off_grid_commands_are_counted_not_applied():
    s, sink = make(carrier(0), 0)
    s.start(0.0)
    s.on_command(0, TWIST0, 0.01)
    s.on_command(0, TWIST0 * 2, 0.02)                # a repeat of an applied step
    s.on_command(1_500_000, TWIST0, 0.03)           # 1.5 ms: not on this graph's T
    s.on_command(5_000_000, TWIST0, 0.04)           # a state not yet published
    assert s.counters['stale_commands'] == 1
    assert s.counters['rejected_stamp'] == 1 and s.counters['rejected_future'] == 1
    assert s.c == 1 and s.k == 1


def test_commands_after_a_missing_one_wait_for_it():
    s, sink = make(carrier(3), 3)
    s.start(0.0)
    s.on_command(1 * s.period_ns, TWIST0, 0.01)      # 0 is late
    assert s.c == 0
    s.on_command(0, TWIST0, 0.02)
    assert s.c == 2 and s.k == 5


def test_watchdog_stops_ramps_to_rest_and_resumes():
    s, sink = make(carrier(0), 0, steps=None, watchdog_timeout=1.0)
    s.start(0.0)
    for k in range(5):
        s.on_command(k * s.period_ns, TWIST0, 0.001 * (k + 1))
    s.on_tick(0.5)
    assert s.stop_cause is None
    s.on_tick(1.1)                                   # 1.095 s without a command
    assert s.stop_cause.startswith('stale command') and not s.stop_latched
    assert sink.status[-1] == (5, s.stop_cause)
    for i in range(1, 40):
        s.on_tick(1.1 + 0.01 * i)                    # steps on its own, at the run's pace
    assert s.k > 5
    speed = [np.linalg.norm(st[7:10]) for _, st in sink.states[5:]]
    assert speed[-1] < speed[0]                      # slowing down, not jumping
    assert np.linalg.norm(s.held[:3]) < 0.05
    assert np.all(np.diff(speed[1:]) <= 1e-9)
    k = s.k
    s.on_command(k * s.period_ns, TWIST0, 1.6)       # the loop is back
    assert s.stop_cause is None and s.counters['resumes'] == 1
    assert sink.resent[-1] == k


def test_a_safety_limit_latches_a_stop_that_ramps_every_command():
    s, sink = make(carrier(0), 0, steps=None)
    s.start(0.0)
    s.on_command(0, TWIST0, 0.001)
    s.on_command(s.period_ns, np.array([0.9, 0, 0, 0, 0, 0]), 0.002)   # above 0.5 m/s
    assert s.stop_latched and 'speed 0.9 m/s above the limit 0.5 m/s' in s.stop_cause
    before = np.linalg.norm(s.held[:3])
    s.on_command(2 * s.period_ns, np.array([0.3, 0, 0, 0, 0, 0]), 0.003)
    assert np.linalg.norm(s.held[:3]) == pytest.approx(before - 0.5 * T)


def test_realtime_runs_the_due_steps_and_counts_late_ones():
    s, sink = make(carrier(0), 0, steps=None, timing='realtime', realtime_max_catchup=10)
    s.start(10.0)
    s.on_tick(10.0011)
    assert s.k == 1 and s.timing['late_steps'] == 0
    s.on_tick(10.0035)                              # states 2 and 3 were due
    assert s.k == 3 and s.timing['late_steps'] == 1  # state 2 ran 1.5 ms late
    s.on_command(3 * s.period_ns, TWIST0, 10.0036)
    s.on_tick(10.0041)
    assert s.k == 4 and s.command_step(4) == 3
    assert s.counters['held_commands'] == 3          # steps 0-2 had no command of their own


def test_realtime_overrun_skips_and_moves_the_clock():
    s, sink = make(carrier(0), 0, steps=None, timing='realtime', realtime_max_catchup=5)
    s.start(0.0)
    s.on_tick(0.0201)                               # 20 steps due: 5 run, 15 skipped
    assert s.k == 5
    assert s.timing['overruns'] == 1 and s.timing['skipped_steps'] == 15
    s.on_tick(0.0211)                               # on time again after the re-anchor
    assert s.k == 6 and s.timing['overruns'] == 1


def test_lockstep_finishes_when_every_command_is_in():
    s, sink = make(carrier(3), 3, steps=10)
    run_lockstep(s, sink, order_seed=3)
    assert s.k == 10 and s.c == 10 and s.finished
    assert [k for k, _ in sink.states] == list(range(11))


def test_realtime_keeps_the_wall_clock_and_reports_it():
    """Ticks every 1.3 periods: every due step runs, simulated time stays with the wall
    clock (state k at t0 + k·T), and the rate report counts the run to its last step."""
    s, sink = make(carrier(0), 0, steps=100, timing='realtime', realtime_max_catchup=10)
    s.start(5.0)
    now = 5.0
    while not s.finished:
        now += 1.3 * T
        s.on_tick(now)
        assert s.k == min(100, int((now - 5.0) / T + 1e-9))
    report = s.rate_report(now + 3.0)          # shutdown later does not count
    assert report['wall_time_ms'] == int((now - 5.0) * 1000)
    assert s.timing['overruns'] == 0 and s.timing['skipped_steps'] == 0

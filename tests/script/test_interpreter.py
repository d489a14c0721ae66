from __future__ import annotations

from collections.abc import Callable

import pytest

from rtde_emu.script import Interpreter, compile_script
from rtde_emu.script.evaluator import SLICE_INSTRUCTIONS

from .conftest import FakeRobot, Runner

Start = Callable[..., Runner]


def urbasic_send_program(prg: str) -> str:
    """The text URBasic's SendProgram puts on the wire for ``prg`` (clients.md).

    Status bit 0 goes after the first ``"):\\n"``, bit 1 before the last ``end``; text that
    does not start with ``def`` is wrapped in ``def script():``.
    """
    if not prg.startswith("def "):
        return (
            "def script():\n  write_output_boolean_register(0, True)\n  "
            + prg
            + "\n  write_output_boolean_register(1, True)\nend\n"
        )
    prg = prg.replace("):\n", "):\n  write_output_boolean_register(0, True)\n", 1)
    cut = prg.rfind("end")
    return prg[:cut] + "\n  write_output_boolean_register(1, True)\n" + prg[cut:]


# Programs as URBasic generates them (movestr lines: a space after "(", two before "r=").
URBASIC_MOVE_J = urbasic_send_program(
    "def move_j():\n"
    "    movej( [1.3962634015954636, -1.5707963267948966, 0, -0.0, -1.5708, 0.0],"
    " a=1.4, v=1.05,  r=0)\n"
    "\nend\n"
)
URBASIC_MOVE_L = urbasic_send_program(
    "def move_l():\n    movel( p[0.3, -0.1, 0.2, 0.0, 3.14, 0.0], a=1.2, v=0.25,  r=0)\n\nend\n"
)
URBASIC_IK = urbasic_send_program(
    "def calculate_inverse_kin():\n"
    "  kin = get_inverse_kin(p[0.3, -0.1, 0.2, 0.0, 3.14, 0.0],"
    " [0.0, -1.57, 1.57, -1.57, -1.57, 0.0], maxPositionError=1e-10, maxOrientationError=1e-10)\n"
    "  write_output_float_register(0, kin[0])\n"
    "  write_output_float_register(1, kin[1])\n"
    "  write_output_float_register(2, kin[2])\n"
    "  write_output_float_register(3, kin[3])\n"
    "  write_output_float_register(4, kin[4])\n"
    "  write_output_float_register(5, kin[5])\n"
    "end\n"
)
URBASIC_RESET = (
    "def resetRegister():\n  write_output_boolean_register(0, False)\n"
    "  write_output_boolean_register(1, False)\nend\n"
)


# --- URBasic / ISCoin programs ------------------------------------------------------------


def test_urbasic_move_j_runs_the_joint_move_between_the_status_bits(
    start: Start, robot: FakeRobot
) -> None:
    r = start(URBASIC_MOVE_J)
    r.step()
    assert robot.out_bool == {0: True}
    target = [1.3962634015954636, -1.5707963267948966, 0.0, -0.0, -1.5708, 0.0]
    assert robot.motions() == [("movej", target, False, 1.4, 1.05, 0.0, 0.0)]
    r.run()
    assert robot.out_bool == {0: True, 1: True}
    assert r.interp.error is None


def test_urbasic_move_l_sends_a_pose_target(start: Start, robot: FakeRobot) -> None:
    r = start(URBASIC_MOVE_L)
    r.run()
    assert robot.motions() == [
        ("movel", [0.3, -0.1, 0.2, 0.0, 3.14, 0.0], True, 1.2, 0.25, 0.0, 0.0)
    ]
    assert robot.out_bool == {0: True, 1: True}


def test_urbasic_inverse_kinematics_program_fills_float_registers(
    start: Start, robot: FakeRobot
) -> None:
    r = start(URBASIC_IK)
    assert r.run() == 1
    assert robot.calls[0] == (
        "get_inverse_kin",
        [0.3, -0.1, 0.2, 0.0, 3.14, 0.0],
        [0.0, -1.57, 1.57, -1.57, -1.57, 0.0],
        1e-10,
        1e-10,
        None,
    )
    assert [robot.out_float[i] for i in range(6)] == robot.ik_solution
    assert robot.out_bool == {0: True, 1: True}


def test_urbasic_inverse_kinematics_without_qnear(start: Start, robot: FakeRobot) -> None:
    start(
        "kin = get_inverse_kin(p[0.3, -0.1, 0.2, 0.0, 3.14, 0.0],"
        " maxPositionError=1e-10, maxOrientationError=1e-10)"
        "\nwrite_output_float_register(0, kin[0])"
    ).run()
    assert robot.calls[0][2] is None and robot.out_float[0] == 0.1


def test_urbasic_reset_register_program_clears_both_bits(start: Start, robot: FakeRobot) -> None:
    robot.out_bool.update({0: True, 1: True})
    assert start(URBASIC_RESET).run() == 1
    assert robot.out_bool == {0: False, 1: False}


def test_urbasic_empty_program_finishes_on_the_first_tick(start: Start, robot: FakeRobot) -> None:
    r = start(urbasic_send_program("def empty():\nend\n"))
    assert r.run() == 1 and r.interp.error is None
    assert robot.out_bool == {0: True, 1: True}


def test_urbasic_wrapped_bare_command(start: Start, robot: FakeRobot) -> None:
    r = start(urbasic_send_program("stopl(0.5)"))
    r.run()
    assert robot.motions() == [("stopl", 0.5)] and robot.out_bool == {0: True, 1: True}


def test_urbasic_waypoint_list_with_blends_and_final_stop(start: Start, robot: FakeRobot) -> None:
    text = (
        "def move_l():\n"
        "    movel( p[0.3, -0.1, 0.2, 0.0, 3.14, 0.0], a=1.2, v=0.25,  r=0.01)\n"
        "    movel( p[0.3, 0.1, 0.2, 0.0, 3.14, 0.0], a=1.2, v=0.25,  r=0)\n"
        "    stopl(1.2)\n"
        "\nend\n"
    )
    start(text).run()
    assert [(m[0], m[-1]) for m in robot.motions()] == [
        ("movel", 0.01),
        ("movel", 0.0),
        ("stopl", 1.2),
    ]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "movej([0,-1.57,1.57,-1.57,-1.57,0.2], a=0.5, v=0.5, r=0)",
            ("movej", [0, -1.57, 1.57, -1.57, -1.57, 0.2], False, 0.5, 0.5, 0.0, 0.0),
        ),
        (
            "movej([0.0, -1.2, 1.0, -1.0, -1.5, 0.0], a=1.2, v=0.25)",
            ("movej", [0.0, -1.2, 1.0, -1.0, -1.5, 0.0], False, 1.2, 0.25, 0.0, 0.0),
        ),
        ("stopj(2.0)", ("stopj", 2.0)),
        ("stopl(3)", ("stopl", 3.0)),
    ],
    ids=["urx-movej", "movej-defaults", "stopj", "stopl-int"],
)
def test_bare_motion_lines(
    start: Start, robot: FakeRobot, text: str, expected: tuple[object, ...]
) -> None:
    start(text).run()
    assert robot.motions() == [expected]


def test_bare_set_tcp(start: Start, robot: FakeRobot) -> None:
    start("set_tcp(p[0, 0, 0.1, 0, 0, 0])").run()
    assert robot.calls == [("set_tcp", [0.0, 0.0, 0.1, 0.0, 0.0, 0.0])]


def test_ur_rtde_custom_script_function(start: Start, robot: FakeRobot) -> None:
    # sendCustomScriptFunction: tab-indented user lines between the two `0 +0` writes.
    text = (
        "def my_func():\n\twrite_output_integer_register(0 +0, 1)\n"
        '\tmovej([0, -1.57, 0, -1.57, 0, 0])\n\ttextmsg("done")\n'
        "\twrite_output_integer_register(0 +0, 2)\nend\n"
    )
    r = start(text)
    r.step()
    assert robot.out_int == {0: 1}
    r.run()
    assert robot.out_int == {0: 2} and robot.messages == ["done"]


def test_unused_locals_and_a_keyword_fed_from_another_name(start: Start, robot: FakeRobot) -> None:
    # Gotcha 6: the 5.26 script passes `viscous_scale=viscous_scaling`; legal, not a warning.
    text = (
        "def prog():\n  def torque(t, viscous_scale=1.0, coulomb_scale=1.0):\n"
        "    unused = 5\n    return t * viscous_scale\n  end\n"
        "  viscous_scaling = 0.5\n  coulomb_scaling = 2\n"
        "  write_output_float_register(0, torque(4, viscous_scale=viscous_scaling))\nend"
    )
    start(text).run()
    assert robot.out_float == {0: 2.0}


# --- motion timing ---------------------------------------------------------------------------


def test_motion_blocks_the_thread_until_the_handle_is_done(start: Start, robot: FakeRobot) -> None:
    robot.motion_ticks = 10
    r = start("movej([0,0,0,0,0,0])\nwrite_output_integer_register(0, 7)")
    r.step(10)
    assert robot.out_int == {}
    r.step()
    assert robot.out_int == {0: 7} and r.interp.finished


def test_a_motion_takes_at_least_one_tick(start: Start, robot: FakeRobot) -> None:
    robot.motion_ticks = 0
    r = start("movej([0,0,0,0,0,0])\nwrite_output_integer_register(0, 7)")
    r.step()
    assert robot.out_int == {}
    r.step()
    assert robot.out_int == {0: 7}


def test_pose_target_means_inverse_kinematics_and_list_means_joints(
    start: Start, robot: FakeRobot
) -> None:
    start(
        "movej(p[0.3, 0, 0.2, 0, 3.14, 0])\nmovel([0, -1.57, 0, -1.57, 0, 0])\n"
        "q = get_actual_joint_positions()\nmovej(q)"
    ).run()
    assert [(m[0], m[2]) for m in robot.motions()] == [
        ("movej", True),
        ("movel", False),
        ("movej", False),
    ]


def test_keyword_arguments_in_any_order_and_defaults(start: Start, robot: FakeRobot) -> None:
    start("movej([0,0,0,0,0,0], r=0.05, v=0.5)\nmovel(p[0.3,0,0.2,0,3.14,0], 0.5, t=2)").run()
    assert robot.motions() == [
        ("movej", [0.0] * 6, False, 1.4, 0.5, 0.0, 0.05),
        ("movel", [0.3, 0.0, 0.2, 0.0, 3.14, 0.0], True, 0.5, 0.25, 2.0, 0.0),
    ]


def test_bad_motion_target_is_a_runtime_error_at_the_call(start: Start) -> None:
    r = start("def f():\n  x = 1\n  movej([0, 0, 0])\nend")
    r.run()
    err = r.interp.error
    assert err is not None and (err.line, err.column) == (3, 3) and "6" in err.message


def test_constant_lists_and_poses_are_fresh_on_every_pass(start: Start, robot: FakeRobot) -> None:
    # the compiler folds constant lists and poses into one value; changing a variable that
    # was set from one must not change what the next pass of the loop gets
    start(
        "def f():\n  i = 0\n  while i < 2:\n    q = [0.1, -0.2, 0, 0, 0, -0.0]\n"
        "    movej(q)\n    q[0] = 5\n    x = p[0.3, 0, 0.2, 0, -3.14, 0]\n    movel(x)\n"
        "    x[2] = 9\n    i = i + 1\n  end\nend"
    ).run()
    joint = ("movej", [0.1, -0.2, 0.0, 0.0, 0.0, 0.0], False, 1.4, 1.05, 0.0, 0.0)
    line = ("movel", [0.3, 0.0, 0.2, 0.0, -3.14, 0.0], True, 1.2, 0.25, 0.0, 0.0)
    assert robot.motions() == [joint, line, joint, line]


def test_a_pose_of_a_string_is_still_a_runtime_error_at_its_position(start: Start) -> None:
    r = start('def f():\n  x = 1\n  movel(p[0, 0, "a", 0, 0, 0])\nend')
    r.run()
    err = r.interp.error
    assert err is not None and (err.line, err.column) == (3, 9), err


# --- sleep and sync ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("seconds", "ticks"), [(0.002, 1), (0.01, 5), (0.011, 6), (0.5, 250), (0, 0)]
)
def test_sleep_lasts_ceil_of_seconds_over_steptime_ticks(
    start: Start, robot: FakeRobot, seconds: float, ticks: int
) -> None:
    r = start(f"sleep({seconds})\nwrite_output_boolean_register(0, True)")
    # The statement after the sleep runs in the tick after the sleep's last tick.
    assert r.until(lambda: 0 in robot.out_bool) == ticks + 1


def test_sync_yields_exactly_one_tick(start: Start, robot: FakeRobot) -> None:
    r = start(
        "i = 0\nwhile i < 3:\n  i = i + 1\n  write_output_integer_register(0, i)\n  sync()\nend"
    )
    seen = []
    while not r.interp.finished:
        r.step()
        seen.append(robot.out_int.get(0))
    assert seen == [1, 2, 3, 3]


def test_waiting_propagates_through_nested_user_calls_inside_expressions(
    start: Start, robot: FakeRobot
) -> None:
    # `outer` is defined before the function that actually waits.
    text = (
        "def prog():\n  def outer(k):\n    return middle() * k + 1\n  end\n"
        "  def middle():\n    return inner() + 1\n  end\n"
        "  def inner():\n    sleep(0.004)\n    return 1\n  end\n"
        "  write_output_integer_register(0, [outer(3), 0][0])\nend"
    )
    r = start(text)
    assert r.until(lambda: 0 in robot.out_int) == 3
    assert robot.out_int[0] == 7 and r.interp.error is None


def test_negative_sleep_is_a_runtime_error(start: Start) -> None:
    r = start("sleep(-1)")
    r.run()
    assert r.interp.error is not None and "negative" in r.interp.error.message


# --- runaway loops, recursion -------------------------------------------------------------------


def test_runaway_loop_is_suspended_each_tick_then_stops_with_budget_error(
    start: Start, robot: FakeRobot
) -> None:
    r = start(
        "def f():\n  x = 0\n  while True:\n    x = x + 1\n"
        "    write_output_integer_register(0, x)\n  end\nend"
    )
    r.step()  # one tick runs one slice of the loop, then the thread waits for the next frame
    first = robot.out_int[0]
    assert not r.interp.finished and 0 < first <= SLICE_INSTRUCTIONS // 3
    r.step()
    assert robot.out_int[0] > first  # and goes on from where it was
    ticks = 2
    while not r.interp.finished and ticks < 1000:
        r.step()
        ticks += 1
    err = r.interp.error
    assert err is not None and err.message == "Runtime too much behind" and err.line in (3, 4, 5)
    # 100,000 instructions without waiting, a slice per tick
    assert 100_000 // SLICE_INSTRUCTIONS <= ticks <= 100_000 // SLICE_INSTRUCTIONS + 2


def test_a_critical_section_is_never_suspended(start: Start, robot: FakeRobot) -> None:
    r = start(
        "enter_critical\ni = 0\nwhile i < 2000:\n  i = i + 1\nend\n"
        "write_output_integer_register(0, i)\nexit_critical"
    )
    r.step()
    assert robot.out_int[0] == 2000


def test_recursion_is_suspended_like_a_loop(start: Start, robot: FakeRobot) -> None:
    r = start(
        "def fib(n):\n  if n < 2:\n    return n\n  end\n  return fib(n - 1) + fib(n - 2)\nend\n"
        "write_output_integer_register(0, fib(14))"
    )
    r.step()
    assert not r.interp.finished  # fib(14) is ~3,000 calls: more than a slice
    r.run()
    assert r.interp.error is None and robot.out_int[0] == 377


def test_empty_infinite_loop_is_caught_too(start: Start) -> None:
    r = start("while True:\nend", instruction_budget=1000)
    r.step(1000 // SLICE_INSTRUCTIONS + 1)
    assert r.interp.error is not None and r.interp.error.message == "Runtime too much behind"


def test_loop_with_sync_runs_forever_without_budget_error(start: Start, robot: FakeRobot) -> None:
    r = start(
        "i = 0\nwhile True:\n  i = i + 1\n  write_output_integer_register(0, i)\n  sync()\nend",
        instruction_budget=50,
    )
    r.step(500)
    assert not r.interp.finished and robot.out_int[0] == 500


def test_budget_is_per_tick_not_per_program(start: Start, robot: FakeRobot) -> None:
    # 30 statements per tick, 100 ticks: far more than the budget in total.
    text = (
        "n = 0\nwhile n < 100:\n  i = 0\n  while i < 10:\n    i = i + 1\n  end\n  n = n + 1\n"
        "  sync()\nend"
    )
    r = start(text, instruction_budget=40)
    r.run()
    assert r.interp.error is None


def test_unbounded_recursion_stops_with_a_clear_error(start: Start) -> None:
    r = start("def f(n):\n  return f(n + 1)\nend\nx = f(0)")
    r.run()
    err = r.interp.error
    assert err is not None and "depth" in err.message and err.line == 2


def test_bounded_recursion_returns_values(start: Start, robot: FakeRobot) -> None:
    start(
        "def fact(n):\n  if n <= 1:\n    return 1\n  end\n  return n * fact(n - 1)\nend\n"
        "write_output_integer_register(0, fact(10))"
    ).run()
    assert robot.out_int[0] == 3628800


# --- scoping at run time ------------------------------------------------------------------------


def test_function_assigns_existing_global_without_keyword(start: Start, robot: FakeRobot) -> None:
    text = (
        "def prog():\n  counter = 0\n  def bump():\n    counter = counter + 1\n  end\n"
        "  bump()\n  bump()\n  write_output_integer_register(0, counter)\nend"
    )
    start(text).run()
    assert robot.out_int[0] == 2


def test_function_locals_are_fresh_per_call_and_invisible_outside(
    start: Start, robot: FakeRobot
) -> None:
    text = (
        "def prog():\n  global tmp = 5\n  def f(a):\n    local tmp = a\n    tmp = tmp * 2\n"
        "    return tmp\n  end\n"
        "  write_output_integer_register(0, f(3))\n  write_output_integer_register(1, tmp)\nend"
    )
    start(text).run()
    assert robot.out_int == {0: 6, 1: 5}


def test_default_parameters(start: Start, robot: FakeRobot) -> None:
    start(
        'def f(a, b=10, gripper_socket="1"):\n  return a + b\nend\n'
        "write_output_integer_register(0, f(1))\nwrite_output_integer_register(1, f(1, b=2))"
    ).run()
    assert robot.out_int == {0: 11, 1: 3}


def test_reading_an_uninitialised_global_is_a_runtime_error(start: Start) -> None:
    r = start("def prog():\n  def f():\n    return late\n  end\n  x = f()\n  late = 1\nend")
    r.run()
    err = r.interp.error
    assert err is not None and (err.message, err.line) == ("variable late is not initialized", 3)


def test_lists_are_values(start: Start, robot: FakeRobot) -> None:
    text = (
        "def prog():\n  a = [1, 2, 3]\n  b = a\n  b[0] = 9\n  def change(l):\n    l[1] = 7\n"
        "    return l\n  end\n"
        "  c = change(a)\n  write_output_integer_register(0, a[0])\n"
        "  write_output_integer_register(1, a[1])\n"
        "  write_output_integer_register(2, b[0])\n  write_output_integer_register(3, c[1])\nend"
    )
    start(text).run()
    assert robot.out_int == {0: 1, 1: 2, 2: 9, 3: 7}


def test_pose_element_assignment_and_subscript_of_bound_p(start: Start, robot: FakeRobot) -> None:
    text = (
        "def prog():\n  def scale_pose(p, factor):\n"
        "    return p[p[0] * factor, p[1] * factor, p[2], p[3], p[4], p[5]]\n  end\n"
        "  pose = p[0.1, 0.2, 0.3, 0, 0, 0]\n  pose[2] = 0.5\n  s = scale_pose(pose, 2)\n"
        "  write_output_float_register(0, s[0])\n  write_output_float_register(1, s[2])\nend"
    )
    r = start(text)
    r.run()
    assert r.interp.error is None and robot.out_float == {0: 0.2, 1: 0.5}


def test_matrix_read_with_two_indices(start: Start, robot: FakeRobot) -> None:
    start(
        "m = [[1, 2], [3, 4]]\nm[1, 0] = 30\nwrite_output_integer_register(0, m[1, 0] + m[0, 1])"
    ).run()
    assert robot.out_int[0] == 32


# --- threads -------------------------------------------------------------------------------------


def test_run_join_thread(start: Start, robot: FakeRobot) -> None:
    text = (
        "def prog():\n  thread worker():\n    sleep(0.01)\n"
        "    write_output_integer_register(1, 1)\n  end\n"
        "  h = run worker()\n  write_output_integer_register(0, 1)\n  join h\n"
        "  write_output_integer_register(2, 1)\nend"
    )
    r = start(text)
    r.step()
    assert robot.out_int == {0: 1}
    steps = r.run()
    # The worker sleeps 5 ticks and finishes in the 6th; main is scheduled before it, so
    # it sees the end one tick later.
    assert robot.out_int == {0: 1, 1: 1, 2: 1} and steps == 6


def test_kill_stops_a_thread_and_handles_compare_unequal_to_zero(
    start: Start, robot: FakeRobot
) -> None:
    text = (
        "def prog():\n  global n = 0\n  thrd = 0\n  thread counter():\n    while True:\n"
        "      n = n + 1\n      sync()\n    end\n  end\n"
        "  thrd = run counter()\n  sleep(0.02)\n  if thrd != 0:\n    kill thrd\n    thrd = 0\n"
        "  end\n"
        "  stopped_at = n\n  sleep(0.02)\n  write_output_integer_register(0, stopped_at)\n"
        "  write_output_integer_register(1, n)\n"
        "  write_output_boolean_register(0, thrd == 0)\nend"
    )
    r = start(text)
    r.run()
    assert r.interp.error is None
    assert robot.out_int[0] == robot.out_int[1] == 10 and robot.out_bool[0] is True


def test_threads_interleave_one_slice_per_tick(start: Start, robot: FakeRobot) -> None:
    text = (
        "def prog():\n  global log = 0\n  thread t():\n    while True:\n      log = log * 10 + 2\n"
        "      sync()\n    end\n  end\n"
        "  h = run t()\n  i = 0\n  while i < 3:\n    log = log * 10 + 1\n    i = i + 1\n"
        "    sync()\n  end\n"
        "  kill h\n  write_output_integer_register(0, log)\nend"
    )
    start(text).run()
    # main: 1, new thread runs in the same tick after it: 2; then 1,2 per tick.
    assert robot.out_int[0] == 121212


def test_thread_kills_itself(start: Start, robot: FakeRobot) -> None:
    text = (
        "def prog():\n  global h = 0\n  thread t():\n    write_output_integer_register(0, 1)\n"
        "    kill h\n"
        "    write_output_integer_register(0, 2)\n  end\n  h = run t()\n  sleep(0.01)\nend"
    )
    r = start(text)
    r.run()
    assert r.interp.error is None and robot.out_int[0] == 1


def test_program_ends_when_main_ends_even_with_threads_running(start: Start) -> None:
    r = start(
        "def prog():\n  thread forever():\n    while True:\n      sync()\n    end\n  end\n"
        "  h = run forever()\n  sleep(0.004)\nend"
    )
    assert r.interp.thread_count == 1
    r.step()
    assert r.interp.thread_count == 2
    assert r.run() == 2 and r.interp.thread_count == 0


def test_critical_section_is_atomic_between_waits_but_lets_others_run_while_it_waits(
    start: Start, robot: FakeRobot
) -> None:
    # UR's External Control script waits on a socket read inside a critical section in its
    # main loop while its servo thread runs servoj inside another one: both must progress.
    text = (
        "def prog():\n  global a = 0\n  global b = 0\n  thread other():\n    while True:\n"
        "      enter_critical\n      b = b + 1\n      sync()\n      exit_critical\n    end\n  end\n"
        "  h = run other()\n  sync()\n  enter_critical\n  before = b\n  x = b\n  y = b\n"
        "  same = (x == before) and (y == before)\n  sleep(0.01)\n  after = b\n  exit_critical\n"
        "  write_output_integer_register(0, after - before)\n"
        "  write_output_boolean_register(0, same)\nend"
    )
    start(text).run()
    assert robot.out_bool[0] is True  # no other thread ran between the section's statements
    assert robot.out_int[0] >= 4  # ... but it ran while the section waited (5 ticks of sleep)


# --- errors, halt, kill, current_line ------------------------------------------------------------


def test_robot_api_error_becomes_runtime_error_at_the_call(start: Start, robot: FakeRobot) -> None:
    robot.ik_solution = None
    r = start("def f():\n  q = get_inverse_kin(p[10, 0, 0, 0, 0, 0])\nend")
    r.run()
    err = r.interp.error
    assert err is not None and (err.message, err.line, err.column) == (
        "Inverse kinematics failed: no solution",
        2,
        7,
    )


def test_runtime_error_in_a_thread_stops_the_program_with_its_position(start: Start) -> None:
    text = (
        "def prog():\n  thread t():\n    sync()\n    q = [1]\n    x = q[5]\n  end\n"
        "  h = run t()\n  while True:\n    sync()\n  end\nend"
    )
    r = start(text)
    r.run()
    err = r.interp.error
    assert err is not None and (err.line, err.column) == (5, 9) and "out of bounds" in err.message


def test_register_address_out_of_range_is_a_runtime_error(start: Start) -> None:
    r = start("write_output_integer_register(48, 1)")
    r.run()
    assert r.interp.error is not None and "out of range" in r.interp.error.message


def test_type_errors_are_runtime_errors_with_position(start: Start) -> None:
    r = start('x = 1\ny = x + "a"')
    r.run()
    err = r.interp.error
    assert err is not None and (err.line, err.column) == (2, 7)


def test_halt_ends_the_program_without_error(start: Start, robot: FakeRobot) -> None:
    r = start(
        "def f():\n  write_output_integer_register(0, 1)\n  halt\n"
        "  write_output_integer_register(0, 2)\nend"
    )
    r.run()
    assert r.interp.finished and r.interp.error is None and robot.out_int[0] == 1


def test_kill_from_the_controller_stops_everything(start: Start, robot: FakeRobot) -> None:
    r = start(
        "i = 0\nwhile True:\n  i = i + 1\n  write_output_integer_register(0, i)\n  sync()\nend"
    )
    r.step(3)
    r.interp.kill()
    r.step(3)
    assert r.interp.finished and r.interp.error is None and robot.out_int[0] == 3


def test_current_line_follows_the_main_thread(start: Start) -> None:
    r = start("def f():\n  x = 1\n  sleep(0.004)\n  movej([0,0,0,0,0,0])\n  y = 2\nend")
    assert r.interp.current_line == 0
    r.step()
    assert r.interp.current_line == 3
    r.step(2)
    assert r.interp.current_line == 4


def test_textmsg_joins_its_arguments(start: Start, robot: FakeRobot) -> None:
    start(
        'textmsg("a", 1)\ntextmsg("RTDE Control Script Loaded")\n'
        'textmsg("pose: ", p[0.1, 0, 0, 0, 0, 0])\n'
        'textmsg(True)\ntextmsg("q=", [1, 2.5])'
    ).run()
    assert robot.messages == [
        "a1",
        "RTDE Control Script Loaded",
        "pose: p[0.1, 0.0, 0.0, 0.0, 0.0, 0.0]",
        "True",
        "q=[1, 2.5]",
    ]


def test_popup_defaults(start: Start, robot: FakeRobot) -> None:
    start('popup("hello")\npopup("bad", "Err", error=True)').run()
    assert robot.calls == [
        ("popup", "hello", "Popup", False, False, False),
        ("popup", "bad", "Err", False, True, False),
    ]


def test_interpreters_of_one_program_are_independent(robot: FakeRobot) -> None:
    prog = compile_script(
        "counter = read_output_integer_register(0) + 1\nwrite_output_integer_register(0, counter)"
    )
    for _ in range(3):
        it = Interpreter(prog, robot)
        it.step()
        assert it.finished
    assert robot.out_int[0] == 3


# --- a control loop in the style of ur_rtde's uploaded script ------------------------------------


RTDE_STYLE = """
def rtde_control():
  global reg_offset_int = # int register offset
0
  global move_thrd = 0
  global cmd_count = 0
  global keep_running = True
  def read_cmd():
    return read_input_integer_register(reg_offset_int +0)
  end
  def signal_ready():
    write_output_integer_register(0 +reg_offset_int, 1)
  end
  def signal_done_with_cmd():
    write_output_integer_register(0 +reg_offset_int, 2)
  end
  def q_from_input_float_registers():
    q = [0, 0, 0, 0, 0, 0]
    i = 0
    while i < 6:
      q[i] = read_input_float_register(i)
      i = i + 1
    end
    return q
  end
  thread move_thread():
    enter_critical
    q = q_from_input_float_registers()
    exit_critical
    movej(q, a=1.4, v=1.05)
    move_thrd = 0
  end
  def process_cmd(cmd):
    if cmd == 1:
      q = q_from_input_float_registers()
      movej(q, a=read_input_float_register(7), v=read_input_float_register(6))
    elif cmd == 2:
      if move_thrd != 0:
        kill move_thrd
      end
      move_thrd = run move_thread()
    elif cmd == 255:
      keep_running = False
    else:
      dummy_op = 1
    end
    cmd_count = cmd_count + 1
    return (True)
  end
  textmsg("RTDE Control Script Loaded (test)")
  signal_ready()
  while keep_running:
    cmd = read_cmd()
    if cmd == 0:
      signal_ready()
    else:
      done = process_cmd(cmd)
      if cmd != 255:
        signal_done_with_cmd()
      end
    end
    sync()
  end
  textmsg("RTDE Control Script Terminated")
end
"""


def test_rtde_style_command_loop(start: Start, robot: FakeRobot) -> None:
    r = start(RTDE_STYLE)
    r.step()
    assert robot.messages == ["RTDE Control Script Loaded (test)"] and robot.out_int[0] == 1
    robot.in_float.update({i: 0.1 * i for i in range(6)} | {6: 0.5, 7: 1.2})
    robot.in_int[0] = 1
    r.until(lambda: robot.out_int[0] == 2)
    assert robot.motions()[-1] == (
        "movej",
        [0.0, 0.1, 0.2, 0.30000000000000004, 0.4, 0.5],
        False,
        1.2,
        0.5,
        0.0,
        0.0,
    )
    robot.in_int[0] = 0
    r.until(lambda: robot.out_int[0] == 1)
    robot.in_int[0] = 2
    r.until(lambda: robot.out_int[0] == 2)
    robot.in_int[0] = 0
    r.step(5)
    assert robot.motions()[-1][0] == "movej" and len(robot.motions()) == 2
    robot.in_int[0] = 255
    r.run(max_steps=10)
    assert r.interp.error is None and robot.messages[-1] == "RTDE Control Script Terminated"

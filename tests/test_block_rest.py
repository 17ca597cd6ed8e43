"""A failed collection leaves that block alone for a rest, not every block: another block in view (one
the bumper just met, say) is collected meanwhile; two failures leave a block alone for longer."""

from shelterbot.behaviours.skills.block_memory import left_alone

REST, FORGET = 12.0, 150.0


def alone(failed, x, y, now):
    return left_alone(failed, x, y, now, failures=2, near=0.25, forget_after=FORGET, rest=REST)


def test_a_block_that_just_failed_rests_while_another_block_does_not():
    failed = [(1.0, 1.0, 100.0)]
    assert alone(failed, 1.05, 1.0, 105.0)  # the same block (pushed a little), 5 s after
    assert not alone(failed, 1.6, 1.0, 105.0)  # another block: collected now
    assert not alone(failed, 1.0, 1.0, 100.0 + REST)  # the rest is over: one failure is not enough


def test_two_failures_leave_a_block_alone_until_they_are_forgotten():
    failed = [(1.0, 1.0, 100.0), (1.1, 1.0, 130.0)]
    assert alone(failed, 1.0, 1.0, 200.0)
    assert not alone(failed, 1.0, 1.0, 100.0 + FORGET + 1.0)  # the first is forgotten: one left
    assert not alone([], 1.0, 1.0, 0.0)

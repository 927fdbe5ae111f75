"""Thread counts from free cores."""

from model.compute import busy_cores, free_threads, usable_cores


def test_threads_fit_the_free_cores():
    assert free_threads(1, cores=2, busy=0) == 2
    assert free_threads(1, cores=2, busy=1) == 1  # one other busy process: one thread, not two
    assert free_threads(1, cores=2, busy=5) == 1  # never zero
    assert free_threads(2, cores=2, busy=0) == 1
    assert free_threads(1, cores=8, busy=0, most=1) == 1 and free_threads(2, cores=8, busy=0, most=3) == 3
    assert free_threads(2, cores=16, busy=4) == 6
    assert free_threads(4, cores=2, busy=0) == 1


def test_this_machine_reads():
    assert usable_cores() >= 1 and busy_cores() >= 0 and 1 <= free_threads() <= usable_cores()

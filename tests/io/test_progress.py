"""The one progress facility (:class:`rotorjax._io.Progress`): tqdm's conventions, plain lines
without a carriage return in a pipe, a bar on a terminal, nothing when quiet."""

import io

from rotorjax._io import Progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_pipe_gets_plain_lines_one_per_unit_of_work():
    stream = io.StringIO()
    with Progress("atlas", 3, "rotor", stream=stream, every=True) as bar:
        for i in range(3):
            bar.update(1, f"chunk {i + 1}/3 committed")
    text = stream.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert len(lines) == 3
    assert lines[0].startswith("atlas: chunk 1/3 committed, 1/3 rotors, ")
    assert "rotors/s" in lines[0] and "ETA" in lines[0]
    assert lines[-1].startswith("atlas: chunk 3/3 committed, 3/3 rotors")


def test_a_pipe_gets_lines_at_a_bounded_rate_and_the_last_one():
    stream = io.StringIO()
    bar = Progress("simulate", 1000, "cycle", stream=stream, interval=3600.0)
    for _ in range(1000):
        bar(1)  # the library's callback form
    bar.close()
    lines = stream.getvalue().splitlines()
    assert lines == [lines[0]] and lines[0].startswith("simulate: 1000/1000 cycles, ")


def test_an_unknown_total_says_the_count_and_rate_and_the_last_progress_on_close():
    stream = io.StringIO()
    bar = Progress("orbits curve", None, "point", stream=stream, interval=3600.0)
    bar.update(1)
    bar.update(1)
    assert stream.getvalue() == ""  # within the interval
    bar.close()
    (line,) = stream.getvalue().splitlines()
    assert line.startswith("orbits curve: 2 points, ") and "ETA" not in line
    bar.set_total(5)
    assert bar.line().startswith("orbits curve: 2/5 points")


def test_quiet_writes_nothing_and_a_terminal_gets_a_tqdm_bar():
    stream = Terminal()
    with Progress("x", 4, "fit", stream=stream, quiet=True, every=True) as bar:
        bar.update(4)
    assert stream.getvalue() == ""
    stream = Terminal()
    with Progress("identify", 4, "fit", stream=stream) as bar:
        bar.update(2, "start 2")
        bar.update(2)
    text = stream.getvalue()
    assert "\r" in text and "identify" in text and "4/4" in text

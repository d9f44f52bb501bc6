"""How fast the single-rotor explorer redraws after a slider moves (issue 18: about a second
for 500 + 500 cycles), and that it compiles nothing after the first run.

    python scripts/bench_explore.py [--transient 500] [--record 500] [--moves 5]

Each move sets a slider of ``rj.explore`` (through the widget, as a user would) and the time
counted is the callback's: the run (``rj.analyse`` with its trajectory) and the update of the
figure; then the figure's rendering (``canvas.draw()``: the Agg image ipympl sends the browser).
"""

import argparse
import time

import rotorjax as rj


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--transient", type=int, default=500)
    ap.add_argument("--record", type=int, default=500)
    ap.add_argument("--moves", type=int, default=5)
    args = ap.parse_args()
    rj.setup_jax(cache="0")  # no persistent cache: the first run's compilation is measured
    from rotorjax.interactive import compilations

    compilations()
    t = time.perf_counter()
    app = rj.explore(transient_cycles=args.transient, record_cycles=args.record)
    first = time.perf_counter() - t
    print(f"first run (compiles): {first:.2f} s, {compilations()} compilations")
    n = compilations()
    for k in range(args.moves):
        value = 0.179 - 0.01 * (k + 1)
        t = time.perf_counter()
        app.sliders["B1"].value = value
        run = time.perf_counter() - t
        t = time.perf_counter()
        app.figure.figure.canvas.draw()
        png = time.perf_counter() - t
        label = app.state.summary()["label"]
        print(f"B1 = {value:.3f}: callback {run:.3f} s + drawing {png:.3f} s ({label})")
    print(f"compilations after the first run: {compilations() - n}")


if __name__ == "__main__":
    main()

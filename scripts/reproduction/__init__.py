"""The reproduction of the seed paper, in pieces: the stages that compute, the checks that judge.

``scripts/reproduce_paper.py`` is the entry point; this package is what it runs. Each module
beside this one is one topic of the paper and holds its *stage* (a function
``stage_x(out, size) -> dict`` that computes and writes its files and returns the measured
numbers) and its *checks* (functions ``check(results, ctx) -> (produced, verdict, why)`` that
decide a claim from those numbers):

- ``conversion``: the rig's dimensionless form, eqs. (29)-(32) and section 7;
- ``cases``: the single rotors of cases (26) and (28), Figs. 5 and 7-10;
- ``duffing``: section 4, Ueda's Duffing equations (21)-(22) and the exact equations (11);
- ``atlas``: the Fig. 4a-c atlases;
- ``rig``: section 8, the rig's atlas over T0 and the unbalance;
- ``bifurcation``: the Fig. 6 sweep along eq. (27).

``claims`` is the table of the paper's claims as data (which stage, which check, which file);
``verdicts`` the shared verdict vocabulary; ``layout`` the sizes of each mode and the files
written; ``report`` runs the checks and writes ``REPRODUCTION.md`` and ``claims.json``. The
paper's own numbers come from :mod:`rotorjax.paper`.

The entry point sets JAX up (``rotorjax._setup.setup_jax``) before it imports this package.
"""

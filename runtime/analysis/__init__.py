"""Analyses on one compiled `DAESystem` (numpy and scipy only, so they run on workers too).

- `linearize`: A, B, C, D about a consistent point; `frequency`: Bode, Nyquist, step, poles,
  zeros, steady state;
- `criteria`: the vocabulary of numbers computed from a result (and their gradients);
- `runs`: many runs of one model, serial, on a process pool or on a Dask cluster (sweeps);
- `optimize`: differential evolution then Nelder-Mead, or L-BFGS-B with exact gradients;
- `sensitivity`: forward sensitivities by the staggered corrector (BDF and Radau).
"""

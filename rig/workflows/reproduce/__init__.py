"""``rig reproduce``: the paper's campaign (Figs 3-8) on the simulated rig, analysed, into one
static HTML report (``report/index.html`` with its PNG figures beside it).

- :mod:`rig.workflows.reproduce.runs`: the dwells of Figs 3 and 4 and the 24 level sweeps of
  Figs 5 and 7 as a campaign (:mod:`rig.workflows.campaign`, on Dask), from the shipped
  protocols. Each run writes one row (``rows: outcome``); the report then analyses each log
  once on the same cluster, for its figures and for the store's rows;
- :mod:`rig.workflows.reproduce.orbits`: the exact orbits the figures compare with, made on
  the cluster before the figures are drawn;
- :mod:`rig.workflows.reproduce.sections`: figure by figure, the paper's statement, the theory
  (the exact continuation of eq 4.10), the simulated rig's measurement and the difference,
  with plain words where the paper's own numbers are inconsistent;
- :mod:`rig.workflows.reproduce.html`: the page, which opens from the file system with no
  server and no script.
"""

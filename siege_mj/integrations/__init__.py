"""siege-mj inside other libraries' frameworks, each an optional extra.

- :mod:`siege_mj.integrations.benchmarl`: the suite's tasks as a BenchMARL ``Task`` enum
  (``pip install siege-mj[benchmarl]``), so BenchMARL's algorithms (MAPPO, IPPO, MASAC, ...)
  train on them;
- :mod:`siege_mj.integrations.torchrl_marl`: what it builds on, without BenchMARL: a task's config,
  its TorchRL ``PettingZooWrapper`` env and the specs and metrics a MARL trainer reads.

The library each module serves is imported inside that module only: importing this package needs
neither.
"""

"""Fleet scale studies (``ssmr fleet``): N namespaced robots over DDS in a bounded number of
processes.

- :mod:`.config`: the fleet file (robots, missions, formation) and its validation;
- :mod:`.host`: one process hosting several robots' nodes;
- :mod:`.run`: the orchestration of hosts and the fleet's result;
- :mod:`.figure`: the fleet's figure.
"""

"""The lab of ``ssmr_control``: what studies the controller.

- :mod:`.bench`: benchmarks and the tuner (``ssmr bench ...``, ``ssmr tune``);
- :mod:`.paper`: the paper reproduction (``ssmr sim reproduce``, ``ssmr sim robot``);
- :mod:`.fleet`: fleet scale studies (``ssmr fleet``);
- :mod:`.soak`: missions back to back over DDS (``ssmr soak``);
- :mod:`.bag_samples`: the sample bags of ``bags/`` (``ssmr bag samples``);
- :mod:`.slip`: the slip sweep of the MuJoCo robot (``ssmr sim slip``);
- :mod:`.region`: stability maps over start poses (``ssmr sim region``), on :mod:`.batch`
  (the batch simulator) and :mod:`.pool` (the spawned process pool);
- :mod:`.figures`: the studies' figures (maps, bars, tables as heat maps, lines);
- :mod:`.cli`: the commands above, registered with ``ssmr`` through its entry-point group
  (named in lab/setup.py).

The lab imports the runtime (``ssmr_control``); the runtime never imports the lab.
"""

"""Validation of svquad's plant against MuJoCo, an independent rigid-multibody engine.

The same vehicle (shell on a free joint, EP1 and EP2 on slide joints, four thrusts with
their yaw reactions at the motor positions, linear drag in the wind) is built in
MuJoCo from the parameter file ``params/default.params``, driven with the same inputs as
svquad's scenario runner, and the trajectories compared channel by channel.

Modules:

* :mod:`validation.params`    -- the parameter file and a scenario's overrides;
* :mod:`validation.frames`    -- NED/FRD (svquad) <-> ENU/FLU (MuJoCo), Euler angles, angle errors;
* :mod:`validation.mjplant`   -- the MJCF model generated from the parameters, and its stepping;
* :mod:`validation.control`   -- a port of ``src/control`` (the cascaded controller);
* :mod:`validation.scenario`  -- scenario files and a port of the runner's event loop;
* :mod:`validation.svquad`    -- runs ``svquad scenario`` and reads its trace;
* :mod:`validation.compare`   -- per-channel agreement figures;
* :mod:`validation.fidelity`  -- replays svquad's own trace through the controller port;
* :mod:`validation.cases`     -- the validation cases and their tolerances;
* :mod:`validation.attribution` -- the paper model's discrepancies taken apart;
* :mod:`validation.report`    -- ``python -m validation.report --out DIR``.

See ``the README's Validation section``.
"""

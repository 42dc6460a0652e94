# Equivalent mutants of make mutation (test/mutation/run.py; docs/testing.md): changes that no
# input can tell from the original. Each is named by its file, function, the original line and
# the mutated line (whitespace collapsed), as run.py prints a survivor, with the reason.
- file: ssmr_control/control/robot_config.py
  function: fake_robot_config
  line: plant = str(values.get("plant", "kinematic"))
  mutant: plant = str(values.get("plant", None))
  reason: 'the default is never used: check_ranges has already read every declared parameter, plant included'
- file: ssmr_control/control/robot_config.py
  function: fake_robot_config
  line: plant = str(values.get("plant", "kinematic"))
  mutant: plant = str(values.get("plant", ))
  reason: 'the default is never used: check_ranges has already read every declared parameter, plant included'
- file: ssmr_control/control/robot_config.py
  function: fake_robot_config
  line: plant = str(values.get("plant", "kinematic"))
  mutant: plant = str(values.get("plant", "XXkinematicXX"))
  reason: 'the default is never used: check_ranges has already read every declared parameter, plant included'
- file: ssmr_control/control/robot_config.py
  function: fake_robot_config
  line: plant = str(values.get("plant", "kinematic"))
  mutant: plant = str(values.get("plant", "KINEMATIC"))
  reason: 'the default is never used: check_ranges has already read every declared parameter, plant included'
- file: ssmr_control/control/config.py
  function: _yaml_value
  line: return '"' + v.replace('"', '\\"') + '"'
  mutant: return '"' + v.replace('XX"XX', '\\"') + '"'
  reason: no declared default contains a double quote, so the escape never applies
- file: ssmr_control/control/config.py
  function: _yaml_value
  line: return '"' + v.replace('"', '\\"') + '"'
  mutant: return '"' + v.replace('"', 'XX\\"XX') + '"'
  reason: no declared default contains a double quote, so the escape never applies
- file: ssmr_control/control/guard.py
  function: OdomGuard.reset
  line: self._agree = 0
  mutant: self._agree = None
  reason: 'the count is never read before a jump sets it to 1: reset() also forgets the candidate'
- file: ssmr_control/control/guard.py
  function: OdomGuard.reset
  line: self._agree = 0
  mutant: self._agree = 1
  reason: 'the count is never read before a jump sets it to 1: reset() also forgets the candidate'
- file: ssmr_control/control/guard.py
  function: OdomGuard.check
  line: self._agree = 0
  mutant: self._agree = None
  reason: 'the count is never read before a jump sets it to 1: an accepted sample also forgets the candidate'
- file: ssmr_control/control/guard.py
  function: OdomGuard.check
  line: self._agree = 0
  mutant: self._agree = 1
  reason: 'the count is never read before a jump sets it to 1: an accepted sample also forgets the candidate'
- file: ssmr_control/control/health.py
  function: _Hold.update
  line: return False
  mutant: return True
  reason: 'an absent condition has no finding: _held returns None whatever the debounce says'
- file: ssmr_control/control/health.py
  function: _Hold.update
  line: 'if self.since is None or now < self.since: # first sighting, or time went back'
  mutant: 'if self.since is None or now <= self.since: # first sighting, or time went back'
  reason: at now == since the reference is set to the value it has
- file: ssmr_control/control/health.py
  function: GraphHealth.update
  line: 'if self._t0 is None or now < self._t0:'
  mutant: 'if self._t0 is None or now <= self._t0:'
  reason: at now == t0 the reference is set to the value it has
- file: ssmr_control/control/health.py
  function: GraphHealth.update
  line: self._held("type_mismatch", now,
  mutant: self._held(None, now,
  reason: the name only keys the finding's debounce; the three keys stay distinct
- file: ssmr_control/control/health.py
  function: GraphHealth.update
  line: self._held("type_mismatch", now,
  mutant: self._held("XXtype_mismatchXX", now,
  reason: the name only keys the finding's debounce; the three keys stay distinct
- file: ssmr_control/control/health.py
  function: GraphHealth.update
  line: self._held("type_mismatch", now,
  mutant: self._held("TYPE_MISMATCH", now,
  reason: the name only keys the finding's debounce; the three keys stay distinct
- file: ssmr_control/control/health.py
  function: GraphHealth.update
  line: self._held("no_subscriber", now,
  mutant: self._held(None, now,
  reason: the name only keys the finding's debounce; the three keys stay distinct
- file: ssmr_control/control/health.py
  function: GraphHealth.update
  line: self._held("no_subscriber", now,
  mutant: self._held("XXno_subscriberXX", now,
  reason: the name only keys the finding's debounce; the three keys stay distinct
- file: ssmr_control/control/health.py
  function: GraphHealth.update
  line: self._held("no_subscriber", now,
  mutant: self._held("NO_SUBSCRIBER", now,
  reason: the name only keys the finding's debounce; the three keys stay distinct
- file: ssmr_control/control/health.py
  function: GraphHealth.update
  line: self._held("no_odometry", now,
  mutant: self._held(None, now,
  reason: the name only keys the finding's debounce; the three keys stay distinct
- file: ssmr_control/control/health.py
  function: GraphHealth.update
  line: self._held("no_odometry", now,
  mutant: self._held("XXno_odometryXX", now,
  reason: the name only keys the finding's debounce; the three keys stay distinct
- file: ssmr_control/control/health.py
  function: GraphHealth.update
  line: self._held("no_odometry", now,
  mutant: self._held("NO_ODOMETRY", now,
  reason: the name only keys the finding's debounce; the three keys stay distinct
- file: ssmr_control/control/health.py
  function: MotionWatch.reset
  line: self._peak = (0.0, 0.0)
  mutant: self._peak = None
  reason: reset() clears the anchor, and the first step after it sets the peak before reading it
- file: ssmr_control/control/health.py
  function: MotionWatch.reset
  line: self._peak = (0.0, 0.0)
  mutant: self._peak = (1.0, 0.0)
  reason: reset() clears the anchor, and the first step after it sets the peak before reading it
- file: ssmr_control/control/health.py
  function: MotionWatch.reset
  line: self._peak = (0.0, 0.0)
  mutant: self._peak = (0.0, 1.0)
  reason: reset() clears the anchor, and the first step after it sets the peak before reading it
- file: ssmr_control/control/health.py
  function: MotionWatch.update
  line: self._peak = (0.0, 0.0)
  mutant: self._peak = None
  reason: while no motion is commanded the anchor is forgotten, and the step that sets a new one sets the peak before reading it
- file: ssmr_control/control/health.py
  function: MotionWatch.update
  line: self._peak = (0.0, 0.0)
  mutant: self._peak = (1.0, 0.0)
  reason: while no motion is commanded the anchor is forgotten, and the step that sets a new one sets the peak before reading it
- file: ssmr_control/control/health.py
  function: MotionWatch.update
  line: self._peak = (0.0, 0.0)
  mutant: self._peak = (0.0, 1.0)
  reason: while no motion is commanded the anchor is forgotten, and the step that sets a new one sets the peak before reading it
- file: ssmr_control/control/progress.py
  function: mission_hash
  line: text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True)
  mutant: text = json.dumps(doc, sort_keys=True, separators=(",", ":"), )
  reason: 'a mission''s numbers are finite (validated on load): allow_nan never matters'
- file: ssmr_control/control/progress.py
  function: mission_hash
  line: text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True)
  mutant: text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)
  reason: 'a mission''s numbers are finite (validated on load): allow_nan never matters'
- file: ssmr_control/control/progress.py
  function: mission_hash
  line: return hashlib.sha256(text.encode("ascii")).hexdigest()
  mutant: return hashlib.sha256(text.encode("ASCII")).hexdigest()
  reason: codec names are case-insensitive ('ASCII' is 'ascii')
- file: ssmr_control/control/progress.py
  function: Progress.to_json
  line: '}, sort_keys=True) + "\n"'
  mutant: '}, sort_keys=None) + "\n"'
  reason: 'key order of the state file''s JSON object: the loader reads the keys by name'
- file: ssmr_control/control/progress.py
  function: Progress.to_json
  line: '}, sort_keys=True) + "\n"'
  mutant: '}, ) + "\n"'
  reason: 'key order of the state file''s JSON object: the loader reads the keys by name'
- file: ssmr_control/control/progress.py
  function: Progress.to_json
  line: '}, sort_keys=True) + "\n"'
  mutant: '}, sort_keys=False) + "\n"'
  reason: 'key order of the state file''s JSON object: the loader reads the keys by name'
- file: ssmr_control/control/progress.py
  function: write_progress
  line: data = record.to_json().encode("utf-8")
  mutant: data = record.to_json().encode("UTF-8")
  reason: codec names are case-insensitive ('UTF-8' is 'utf-8')
- file: ssmr_control/control/progress.py
  function: load_progress
  line: raw = f.read(MAX_BYTES + 1)
  mutant: raw = f.read(None)
  reason: 'reading more than MAX_BYTES + 1 bytes gives the same verdict: a file above MAX_BYTES is refused either way (only the memory used differs)'
- file: ssmr_control/control/progress.py
  function: load_progress
  line: raw = f.read(MAX_BYTES + 1)
  mutant: raw = f.read(MAX_BYTES + 2)
  reason: 'reading more than MAX_BYTES + 1 bytes gives the same verdict: a file above MAX_BYTES is refused either way (only the memory used differs)'
- file: ssmr_control/control/progress.py
  function: load_progress
  line: text = raw.decode("utf-8")
  mutant: text = raw.decode("UTF-8")
  reason: codec names are case-insensitive ('UTF-8' is 'utf-8')
- file: ssmr_control/control/progress.py
  function: ProgressKeeper.__init__
  line: 'self._last: Progress | None = None'
  mutant: 'self._last: Progress | None = ""'
  reason: only compared with a Progress record, which equals neither None nor ''
- file: ssmr_control/control/progress.py
  function: ProgressKeeper.clear
  line: self._last = None
  mutant: self._last = ""
  reason: only compared with a Progress record, which equals neither None nor ''
- file: ssmr_control/control/runner.py
  function: MissionRunner.configure
  line: 'if self._follower is not None and self.mission is not None:'
  mutant: 'if self._follower is not None or self.mission is not None:'
  reason: 'set_mission sets the follower and the mission together: both are None or neither'
- file: ssmr_control/control/runner.py
  function: MissionRunner.set_mission
  line: self.start(now)
  mutant: self.start(None)
  reason: start() does not use its time argument
- file: ssmr_control/control/runner.py
  function: MissionRunner.start
  line: 'if self._follower is None or self.mission is None:'
  mutant: 'if self._follower is None and self.mission is None:'
  reason: 'set_mission sets the follower and the mission together: both are None or neither'
- file: ssmr_control/control/step.py
  function: ControllerCore.__init__
  line: 'self.imu_rx: float | None = None'
  mutant: 'self.imu_rx: float | None = ""'
  reason: read only with an IMU heading, which on_imu stores together with its receipt time
- file: ssmr_control/control/step.py
  function: ControllerCore.set_mission
  line: self.runner.set_mission(mission, self.cfg.autostart, now)
  mutant: self.runner.set_mission(mission, self.cfg.autostart, None)
  reason: MissionRunner.set_mission passes the time only to start(), which does not use it
- file: ssmr_control/control/step.py
  function: ControllerCore.check_clock
  line: self._restart_after_time_jump(now)
  mutant: self._restart_after_time_jump(None)
  reason: the restart passes the time only to MissionRunner.restart_after_time_jump, which does not use it
- file: ssmr_control/control/step.py
  function: ControllerCore.check_clock
  line: self._unclocked = False
  mutant: self._unclocked = None
  reason: 'None is falsy like False: the flag is only tested for truth'
- file: ssmr_control/control/step.py
  function: ControllerCore._restart_after_time_jump
  line: self.runner.restart_after_time_jump(now)
  mutant: self.runner.restart_after_time_jump(None)
  reason: MissionRunner.restart_after_time_jump does not use its time argument
- file: ssmr_control/control/step.py
  function: ControllerCore._ahead
  line: return self.cfg.control_on_odom and self.sim_time and self.odom_stamp > now
  mutant: return self.cfg.control_on_odom and self.sim_time and self.odom_stamp >= now
  reason: at odom_stamp == now both rules stamp the command (and the status) with the same time
- file: ssmr_control/control/step.py
  function: ControllerCore.on_odom
  line: 'def on_odom(self, now: float, stamp: float, pose: Pose, problem: str = "") -> Output | None:'
  mutant: 'def on_odom(self, now: float, stamp: float, pose: Pose, problem: str = "XXXX") -> Output | None:'
  reason: the default only has to be neither 'nonfinite' nor 'quaternion'
- file: ssmr_control/control/step.py
  function: ControllerCore.on_odom
  line: self._restart_after_time_jump(now)
  mutant: self._restart_after_time_jump(None)
  reason: the restart passes the time only to MissionRunner.restart_after_time_jump, which does not use it
- file: ssmr_control/control/step.py
  function: ControllerCore.on_imu
  line: 'def on_imu(self, now: float, yaw: float, problem: str = "", stamp: float | None = None,'
  mutant: 'def on_imu(self, now: float, yaw: float, problem: str = "XXXX", stamp: float | None = None,'
  reason: the default only has to be neither 'nonfinite' nor 'quaternion'
- file: ssmr_control/control/step.py
  function: ControllerCore.step
  line: 'if pose is not None and self.runner.reason == "waiting for odometry":'
  mutant: 'if pose is not None or self.runner.reason == "waiting for odometry":'
  reason: 'the reason ''waiting for odometry'' is set only while running, and every way out of running sets another: with no pose and not running it never holds'
- file: ssmr_control/core/_ops.py
  function: ScalarOps.maximum
  line: return a if a >= b else b
  mutant: return a if a > b else b
  reason: for equal arguments either is the result (only the sign of a zero could differ, and no caller tells -0.0 from 0.0)
- file: ssmr_control/core/_ops.py
  function: ScalarOps.minimum
  line: return a if a <= b else b
  mutant: return a if a < b else b
  reason: for equal arguments either is the result (only the sign of a zero could differ, and no caller tells -0.0 from 0.0)
- file: ssmr_control/core/follower.py
  function: WaypointFollower._start
  line: self.terminal = False
  mutant: self.terminal = None
  reason: 'None is falsy like False: the flag is only tested for truth'
- file: ssmr_control/core/follower.py
  function: WaypointFollower._start
  line: self.backing = False
  mutant: self.backing = None
  reason: 'None is falsy like False: the flag is only tested for truth'
- file: ssmr_control/core/follower.py
  function: WaypointFollower._start
  line: self._outside = False
  mutant: self._outside = None
  reason: 'None is falsy like False: the flag is only tested for truth'
- file: ssmr_control/core/follower.py
  function: WaypointFollower._final_approach
  line: px, _ = icr_error(ex, 0.0, math.cos(eth), math.sin(eth), self.law.params.x_icr)
  mutant: px, _ = icr_error(ex, 1.0, math.cos(eth), math.sin(eth), self.law.params.x_icr)
  reason: the ICR point's along-axis error does not depend on the lateral error passed
- file: ssmr_control/core/follower.py
  function: WaypointFollower._final_approach
  line: self.backing = False
  mutant: self.backing = None
  reason: 'None is falsy like False: the flag is only tested for truth'
- file: ssmr_control/core/follower.py
  function: WaypointFollower._final_approach
  line: self.terminal = False
  mutant: self.terminal = None
  reason: 'None is falsy like False: the flag is only tested for truth'
- file: ssmr_control/core/follower.py
  function: WaypointFollower._settled
  line: self._crossed[i] = False
  mutant: self._crossed[i] = None
  reason: 'None is falsy like False: the flag is only tested for truth'
- file: ssmr_control/core/laws.py
  function: pure_pursuit_law
  line: behind = ops.cos(alpha) < 0.0
  mutant: behind = ops.cos(alpha) <= 0.0
  reason: cos(alpha) is never exactly 0 for a double alpha in (-pi, pi] (pi/2 is not a double)
- file: ssmr_control/core/model.py
  function: euler_step
  line: dx, dy, dth = derivative(x, y, theta, v, w, x_icr, ops)
  mutant: dx, dy, dth = derivative(None, y, theta, v, w, x_icr, ops)
  reason: 'eq. 2 does not depend on the position: derivative() ignores x and y'
- file: ssmr_control/core/model.py
  function: euler_step
  line: dx, dy, dth = derivative(x, y, theta, v, w, x_icr, ops)
  mutant: dx, dy, dth = derivative(x, None, theta, v, w, x_icr, ops)
  reason: 'eq. 2 does not depend on the position: derivative() ignores x and y'
- file: ssmr_control/core/saturation.py
  function: lift_deadband
  line: 'up = (m > 0.0) & (m < 1.0)'
  mutant: 'up = (m > 0.0) & (m <= 1.0)'
  reason: 'at m = 1 the lift divides by 1: the command is unchanged either way'
- file: ssmr_control/core/saturation.py
  function: lift_deadband
  line: 'safe = ops.where(up, m, 1.0)'
  mutant: 'safe = ops.where(up, m, 2.0)'
  reason: 'the divisor where no lift applies only makes the quotient that ops.where then discards'
- file: ssmr_control/core/saturation.py
  function: output_stage
  line: 'if p.deadband_v > 0.0 or p.deadband_w > 0.0:'
  mutant: 'if p.deadband_v >= 0.0 or p.deadband_w > 0.0:'
  reason: 'with both bands 0 the lift finds no factor (m = 0) and returns the command as it is'
- file: ssmr_control/core/saturation.py
  function: output_stage
  line: 'if p.deadband_v > 0.0 or p.deadband_w > 0.0:'
  mutant: 'if p.deadband_v > 0.0 or p.deadband_w >= 0.0:'
  reason: 'with both bands 0 the lift finds no factor (m = 0) and returns the command as it is'

# The PLC map of a TwinCAT 3 project laid out like the thesis's rack (table 2.1 I/O); edit the symbols to yours.
# Format and meaning of every key: docs/plc.md. `dualmotor plc push CONFIG --map thesis-rack ...` writes the
# parameters a config sets; `dualmotor plc record --map thesis-rack ...` reads the channels from the sample ring.
plc:
  ams_port: 851          # the first TwinCAT 3 PLC runtime
  cycle_ms: 1            # the logging task's cycle: h = 1 ms (thesis section 2.1, table 2.1)

# Our configuration key -> the PLC symbol, its IEC type, and the PLC's unit where it is another than ours
# (the PLC holds value * scale). resolution: the most rounding may change a value [our unit]; 0 = an integer
# type must hold it exactly. limit: the largest |value| the PLC takes (a permille key: the drives' 1000, table
# 2.1). The names of the symbols are this map's example, not the thesis's.
parameters:
  controller.k_p_per_s: {symbol: MAIN.fbCtrl.fKp, type: LREAL, unit: 1/s}                        # eq. 4.5
  controller.k_v_permille_per_mm_s: {symbol: MAIN.fbCtrl.fKv, type: LREAL, unit: permille/(mm/s)}  # table 4.1
  controller.k_iv_permille_per_mm: {symbol: MAIN.fbCtrl.fKiv, type: LREAL, unit: permille/mm}      # table 4.5
  controller.velocity_filter_omega_rad_s: {symbol: MAIN.fbCtrl.fOmegaV, type: REAL, unit: rad/s}   # eq. 4.2
  controller.torque_limit_permille: {symbol: MAIN.fbCtrl.nTorqueLimit, type: INT, unit: permille}  # table 2.1
  controller.anti_windup_enabled: {symbol: MAIN.fbCtrl.bAntiWindup, type: BOOL}                     # eq. 4.3
  strategy.thesis.tau_trqctrl_permille: {symbol: MAIN.fbComp.nTauTrqCtrl, type: INT, unit: permille}  # section 5.1
  strategy.contact-keeping.preload_permille: {symbol: MAIN.fbComp.nP0, type: INT, unit: permille}
  strategy.contact-keeping.preload_min_permille: {symbol: MAIN.fbComp.nPmin, type: INT, unit: permille}
  strategy.contact-keeping.fade_gain: {symbol: MAIN.fbComp.fKappa, type: REAL}
  # h is on the total demand of both motors (docs/strategies.md): up to 2 x 1000 permille
  strategy.contact-keeping.hysteresis_permille: {symbol: MAIN.fbComp.nHysteresis, type: INT, unit: permille, limit: 2000}
  # the PLC keeps time constants in seconds (TwinCAT's LREAL seconds of its filter blocks)
  strategy.contact-keeping.observer_time_constant_ms: {symbol: MAIN.fbComp.fTobs, type: LREAL, scale: 0.001, unit: s}
  strategy.contact-keeping.observer_weight: {symbol: MAIN.fbComp.fWeight, type: REAL}
  # gaps in mm, the unit of the PLC's positions (table 2.1 scales ticks to mm)
  strategy.contact-keeping.gap_motor1_um: {symbol: MAIN.fbComp.fGap1, type: LREAL, scale: 0.001, unit: mm}
  strategy.contact-keeping.gap_motor2_um: {symbol: MAIN.fbComp.fGap2, type: LREAL, scale: 0.001, unit: mm}

# The logging channels: raw-log column -> the PLC symbol sampled every cycle (the SymbolName a Scope View export
# names, as `--channels` maps them) and its type. The ring's entries hold them in this order (docs/plc.md).
channels:
  cart_ticks: {symbol: MAIN.nCartTicks, type: UDINT}         # table 2.1: linear encoder
  motor1_ticks: {symbol: MAIN.nMotor1Ticks, type: DINT}      # table 2.1: motor encoders
  motor2_ticks: {symbol: MAIN.nMotor2Ticks, type: DINT}
  tau_m1_meas: {symbol: MAIN.nTauM1Meas, type: INT}          # table 2.1: permille of u_max
  tau_m2_meas: {symbol: MAIN.nTauM2Meas, type: INT}
  tau_m1_ref: {symbol: MAIN.nTauM1Ref, type: INT}
  tau_m2_ref: {symbol: MAIN.nTauM2Ref, type: INT}
  tau_totref: {symbol: MAIN.fbCtrl.fTauTotRef, type: REAL}   # the controller's signals (optional columns)
  tau_ref: {symbol: MAIN.fbCtrl.fTauRef, type: REAL}
  p_traj_mm: {symbol: MAIN.fbTraj.fP, type: LREAL}
  v_traj_mm_s: {symbol: MAIN.fbTraj.fV, type: LREAL}
  a_traj_mm_s2: {symbol: MAIN.fbTraj.fA, type: LREAL}
  s_traj_mm: {symbol: MAIN.fbTraj.fS, type: LREAL}

# The sample ring the host reads in blocks (docs/plc.md, "The sample buffer").
buffer:
  samples: MAIN.stLog.aSamples       # ARRAY[0..length-1] OF ST_LogSample, {attribute 'pack_mode' := '1'}
  length: 2000                       # 2 s at 1 ms: the host may pause that long
  counter: MAIN.stLog.nSamples       # UDINT: entries written since the recording started
  record: MAIN.stLog.bRecord         # BOOL: TRUE starts (resets the counter), FALSE stops
  experiment: MAIN.stLog.sExperiment # STRING(80): what the twin runs (a real PLC may ignore it)
  cycle_counter_type: UDINT          # ST_LogSample's first field: the task's cycle count

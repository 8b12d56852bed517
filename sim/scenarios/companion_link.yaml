# A companion computer on a real autopilot's link, for `rctfc sim --realtime --telemetry realistic`:
# the nominal quadrotor on the ground, an EKF-like state estimate (noise, gyro bias, 10 ms of estimator
# lag) and a serial/UDP link with 5 ms of latency and up to 5 ms of jitter each datagram, 5 ms uplink.
# Every key is documented in nominal.yaml.
name: companion_link
description: Nominal quadrotor behind an autopilot's companion link - EKF-like noise and lag, 5 ms latency, 5 ms jitter.
seed: 0

sensors:
  pos_std_m: 0.005                # EKF position estimate, per axis
  vel_std_m_s: 0.01
  att_std_rad: 0.0017             # 0.1 deg
  rate_std_rad_s: 0.005
  rate_bias_rad_s: 0.002          # per-flight gyro bias left after calibration
  latency_s: 0.01                 # the estimate is this old when it is sent

transport:
  sensor_delay_s: 0.005           # --telemetry realistic: the link's latency to the controller (wall time)
  sensor_jitter_s: 0.005          # plus up to this much per datagram, in order
  actuator_delay_s: 0.005         # setpoints reach the autopilot's loops this late

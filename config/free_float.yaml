# A short push (20 N along +x for 0.1 s: impulse 2 N*s) on the floating mock-up,
# then free drift; no contact object.
/**:
  ros__parameters:
    control_period: 0.001
    seed: 0
    timing: lockstep
satellite_dynamics:
  ros__parameters:
    mass: 100.0
    inertia: [6.0, 0.0, 0.0, 0.0, 6.0, 0.0, 0.0, 0.0, 6.0]
    initial_position: [1.35, 0.0, 1.2]
ft_sensor:
  ros__parameters:
    payload_mass: 100.0
    payload_com: [0.0, 0.0, -0.3]
    noise_force_std: 0.2
    noise_torque_std: 0.02
delay_channel:
  ros__parameters:
    delay_ms: 0.0
tdpa:
  ros__parameters:
    mockup_com: [0.0, 0.0, -0.3]
    pc_mode: standard
robot_plant:
  ros__parameters:
    duration: 1.0
    mockup_mass: 100.0
    mockup_inertia: [6.0, 0.0, 0.0, 0.0, 6.0, 0.0, 0.0, 0.0, 6.0]
    mockup_com: [0.0, 0.0, -0.3]
    initial_position: [1.35, 0.0, 1.5]
    contact_enabled: false
    push_schedule: [0.1, 0.1, 20.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    push_profile: constant

# The capture: the hall with both KR-120s. The client's KR-120 renders a 100 kg
# client tumbling at 2 deg/s about (1, 1, 0.5) (not a principal axis of I = diag(6, 8, 10));
# the servicer's KR-120 renders the 300 kg bus that carries the LWR on its FT sensor
# (the servicer's chain: the sections servicer/*). servicer_arm reaches the handle on the
# client mock-up's +x face, closes the gripper and damps the relative motion; the plant
# welds the grasp when the fingers close on the bar. Both satellites use the passive
# integrator; both TDPAs the plain delay-port observer (the channel observer, which also
# watches the robot's lag, fights the arm's internal forces after the grasp: at 20 ms the
# relative rate then stays at ~0.2 deg/s).
/**:
  ros__parameters:
    control_period: 0.001
    seed: 0
    timing: lockstep
    servicer: true
satellite_dynamics:
  ros__parameters:
    integrator: passive
    mass: 100.0
    inertia: [6.0, 0.0, 0.0, 0.0, 8.0, 0.0, 0.0, 0.0, 10.0]
    initial_position: [1.35, 0.0, 1.2]
    initial_twist: [0.0, 0.001, 0.0, 0.023271056693257727, 0.023271056693257727, 0.011635528346628864]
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
    observer: delay
servicer/satellite_dynamics:
  ros__parameters:
    integrator: passive
    mass: 300.0
    inertia: [40.0, 0.0, 0.0, 0.0, 45.0, 0.0, 0.0, 0.0, 35.0]
    initial_position: [1.35, 0.0, 2.1]
    initial_twist: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
servicer/ft_sensor:
  ros__parameters:
    arm_payload: true
    payload_mass: 0.0
    payload_com: [0.0, 0.0, 0.6]
    compensate_inertia: false
    noise_force_std: 0.2
    noise_torque_std: 0.02
servicer/delay_channel:
  ros__parameters:
    delay_ms: 0.0
servicer/tdpa:
  ros__parameters:
    mockup_com: [0.0, 0.0, 0.6]
    pc_mode: standard
    observer: delay
servicer_arm:
  ros__parameters:
    mockup_com: [0.0, 0.0, -0.3]
    bus_com: [0.0, 0.0, 0.6]
    rest_joints: [0.0, -0.788, 0.0, 1.6293, 0.0, 0.8465, 0.0]
robot_plant:
  ros__parameters:
    plant: hall
    duration: 22.0
    pipeline_depth: 0
    initial_twist: [0.0, 0.001, 0.0, 0.023271056693257727, 0.023271056693257727, 0.011635528346628864]
    mockup_mass: 100.0
    mockup_com: [0.0, 0.0, -0.3]
    initial_position: [1.35, 0.0, 1.5]
    contact_enabled: false
    servicer_initial_position: [1.35, 0.0, 1.5]
    servicer_bus_com: [0.0, 0.0, 0.6]
    arm_initial_joints: [0.27665, -0.89916, 0.05726, 1.81901, 0.39605, 0.92494, -0.20853, 0.04, 0.04]

# Rig of the cooperative-grasping experiments (thesis ch. 4, §4.4): a 7-DoF arm in velocity mode
# (Sawyer through MoveIt Servo) with an ATI Gamma on an ATI Net F/T box and a flat compliant plate.
# sim: the cooperative_transport_world moves the plate and produces the wrench (see
# docs/ch4_cooperative_grasping.md). real: rosbridge v2 on port 9090, Net F/T RDT on UDP port 49152.
# What the simulation knows beyond arm and sensor is offered as roles too, so that the method reads
# devices only: box (motion capture; real: a PoseStamped topic over rosbridge, which a real session
# then needs: without motion capture leave the role out), operator and contact (sim only: on a real
# rig they are stand-ins that say so and the method runs without them, ending a trial when the plate
# rests at the target).
format: 1
name: ch4_sawyer_ft
description: Velocity-controlled arm with a six-axis F/T sensor and a compliant contact plate.
backend: sim
devices:
  arm:
    plugin: velocity_arm
    options:
      real:
        url: ws://localhost:9090                  # rosbridge v2
        twist_topic: /servo_node/delta_twist_cmds # geometry_msgs/TwistStamped, republished continuously
        frame_id: base
        publish_rate_hz: 100                      # Hz
        command_timeout_s: 0.1                    # s without a new command -> zero twist
  ft:
    plugin: ati_netft
    options:
      sim:
        noise_force: 0.05      # N rms
        noise_torque: 0.0025   # N·m rms
      real:
        host: 192.168.1.1
        port: 49152
        counts_per_force: 1000000    # counts/N (cfgcpf of the Gamma's calibration)
        counts_per_torque: 1000000   # counts/(N·m) (cfgcpt)
        contact_offset: 0.02         # m, sensor origin to the plate's surface
  box:
    plugin: mocap_pose
    options:
      body: box                                   # sim: the world's box
      real:
        url: ws://localhost:9090                  # rosbridge v2
        topic: /mocap/box/pose                    # geometry_msgs/PoseStamped of the box's rigid body
        stale_timeout_s: 0.5                      # s without a pose -> fault
  operator:
    plugin: virtual_operator                      # sim only (real: absent)
  contact:
    plugin: patch_contact                         # sim only (real: absent)

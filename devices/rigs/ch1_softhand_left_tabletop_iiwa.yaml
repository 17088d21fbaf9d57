# Rig of the ch. 1 tabletop experiment 3, precision grasp (thesis §1.3.4.2): a left Pisa/IIT SoftHand on a
# KUKA LBR iiwa 14 with an ATI Gamma at the wrist and an overhead depth camera 55-70 cm above the table.
# sim: the tabletop world (MuJoCo) holds table, object, wrist and hand; the arm's wrist follows its
#      straight Cartesian moves, the F/T reads the hand's contact forces, the camera casts rays.
# real: the qb SoftHand on its serial port (qbAPI, 2 Mbaud); the iiwa over rosbridge v2 (MoveIt Cartesian
#      goals, topics named in the arm's real options, docs/arms.md); the Net F/T
#      over RDT/UDP; the depth camera's sensor_msgs/Image (32FC1 m or 16UC1 mm) and CameraInfo over rosbridge.
#      The device options for the real backend are the ones marked "real" below; the world frame of a real
#      rig is the table top's centre (z up), where the camera-to-robot calibration must put it.
format: 1
name: ch1_softhand_left_tabletop_iiwa
description: Left Pisa/IIT SoftHand on a KUKA LBR iiwa, wrist F/T, overhead depth camera (ch. 1 tabletop).
backend: sim
devices:
  hand:
    plugin: pisa_iit_softhand
    options:
      side: left
      port: /dev/ttyUSB0          # real: the qb SoftHand's serial device
      device_id: 1                # real: qbAPI id
  arm:
    plugin: lbr_iiwa
    options:
      base_pos: [-0.6, 0.0, 0.0]  # m, the arm's base in the table-top frame (behind the table's near edge)
      base_yaw: 0.0               # rad, the arm faces +x, across the table
      # the hand's wrist frame in the flange frame: the hand extends along the flange's z (its wrist x,
      # towards the middle finger), the back of the hand along the flange's -x; 45 mm of F/T sensor
      # (ATI Gamma, 33.3 mm) and adapter plate between flange and hand
      wrist_pos: [0.0, 0.0, 0.045]
      wrist_quat: [0.7071068, 0.0, -0.7071068, 0.0]
  camera:
    plugin: depth_camera
  wrist_ft:
    plugin: ati_netft
    options:
      sim:
        noise_force: 0.05         # N rms
        noise_torque: 0.0025      # N·m rms
      real:
        host: 192.168.1.1         # the Net F/T box
        port: 49152               # RDT over UDP
        counts_per_force: 1000000 # counts/N (cfgcpf of the Gamma's calibration)
        counts_per_torque: 1000000

# The paper's Section 4 parameter set (Luo & co., "The periodic impact responses and stability of
# a human body in a vehicle traveling on rough terrain"), as a ROS 2 parameters file.
# One file serves `ros2 run ... --ros-args --params-file`, the pipeline and the CLI (--params).
# half_wheelbase is not given in the paper; 1.1 m reproduces its chassis eigenvalues.
# Every value is written as a float so that ROS accepts it for a DOUBLE parameter.
/**:
  ros__parameters:
    chassis_mass: 1200.0        # M, kg
    chassis_inertia: 2500.0     # J_M, kg m^2
    front_stiffness: 30000.0    # K1, N/m
    rear_stiffness: 40000.0     # K2, N/m
    front_damping: 4000.0       # C1, N s/m
    rear_damping: 4000.0        # C2, N s/m
    half_wheelbase: 1.1         # b, m
    passenger_mass: 150.0       # m, kg
    bar_length: 0.6             # L, m
    seat_stiffness: 400.0       # K3, N m/rad
    seat_damping: 0.0           # C3, N m s/rad (0: Fig. 2; 100: Fig. 3)
    front_wall: 0.5             # a1, m
    rear_wall: 0.3              # a2, m
    front_restitution: 0.8      # mu1
    rear_restitution: 0.8       # mu2
    amplitude: 0.4              # A, m
    wavelength: 10.0            # B, m
    speed: 10.0                 # v, m/s

"""Where each number sits in the arrays the plant's kernels take (no numba here: the plant
fills these arrays without importing the compiler).

``x`` (16): the 12 states of :mod:`protocol.state_vector`, then the four actuator states.
``prm``: the airframe, indices ``P_*``.  ``ext`` (9): external force (NED, N), external moment
(FRD, N*m), wind (NED, m/s), from ``E_*``.  ``pwr``: the power train's parameters, ``W_*``;
``pst``: its state (in/out), ``S_*``; ``cur``: the scratch vector of the bus solution, ``C_*``.
"""

N_PLANT_STATES = 16

# indices into prm
P_MASS, P_IXX, P_IYY, P_IZZ, P_G = 0, 1, 2, 3, 4
P_KD_X, P_KD_Y, P_KD_Z, P_KD_QUAD = 5, 6, 7, 8
P_TAU, P_JR, P_WRENCH_MODE = 9, 10, 11
N_PRM = 12

# indices into ext
E_FORCE, E_MOMENT, E_WIND = 0, 3, 6

# indices into pwr
W_POWERED, W_KE, W_KT, W_RM, W_I0, W_I0_RAMP, W_TOP, W_RPACK, W_CAP_C, W_DRAG = range(10)
N_PWR = 10

# indices into pst
S_CHARGE_C, S_ENERGY_J, S_BUS_V, S_BUS_A, S_POWER_W = 0, 1, 2, 3, 4
S_MAX_BUS_A, S_MAX_MOTOR_A, S_MAX_MOTOR_V, S_PEAK_POWER_W, S_MIN_BUS_V = 5, 6, 7, 8, 9
S_MOTOR_A, S_MOTOR_V = 10, 14          # four each
N_PST = 18

# layout of the scratch vector ``cur`` of the bus solution: motor currents, duties, bus V and A
C_MOTOR_A, C_DUTY, C_BUS_V, C_BUS_A = 0, 4, 8, 9
N_CUR = 10

"""The complete, commented scene that `rotcal sim scene --example` prints.

Every key is shown at its default, so the text documents the format and loads to exactly
the defaults (tests check both). Lengths in mm, angles in deg, unless a key names its unit.
"""

EXAMPLE_SCENE = """\
# A scene for rotcal's virtual four-axis vision CMM: the hidden truth (where the rotary axis
# is, what stands on the table), the hardware, and the error sources. Every key below is
# shown at its default; leave one out to get that default. Lengths are mm, angles deg.

seed = 7                      # the run's draws: where an axis comes to rest, the table's
                              # random error, the pixels' noise
# machine_seed = 7            # the machine's own draws: scale errors, the table's systematic
                              # error, true pixel size and roll, texture offsets. Left out,
                              # it is the seed: give two scenes one machine_seed and two seeds
                              # for two runs on one machine (docs/virtual-machine.md)

[axis]                        # the true rotary axis, machine frame
origin = [204.8328, 278.4686, -10.2804]   # mm, where the axis meets the table top
                                          # (the paper's calibrated O_R)
direction = [0.0, 0.0, 1.0]   # normalised on load; at most 1 deg from +Z

[table]                       # the rotary table (Yaskawa SGMCS direct drive)
radius = 100.0                # mm; artifacts must stand inside it
thickness = 25.0              # mm, below the table top
albedo = 0.25                 # dark anodised top and rim
encoder_bits = 20             # readings are multiples of 2^-20 turn
speed_deg_s = 90.0            # trapezoidal profile: top speed,
accel_deg_s2 = 360.0          # acceleration,
settle_s = 0.2                # and settling time after each move
home_deg = 0.0                # angle at power-up and after `home`

[cmm]                         # the CMM's X, Y, Z (PEARL 555): readings of the focal point
x_range = [0.0, 500.0]        # mm, travel; a target outside is refused before moving
y_range = [0.0, 500.0]
z_range = [-300.0, 200.0]
home = [0.0, 0.0, 200.0]      # mm, position at power-up and after `home`
resolution = 0.0005           # mm, scale reading step (0.5 um)
speed_mm_s = 50.0             # trapezoidal profile of each axis (axes move together,
accel_mm_s2 = 200.0           # each on its own profile; the slowest sets the time)
settle_s = 0.1

[camera]                      # Daheng MER (Sony IMX252) behind a MORITEX 3x telecentric
width_px = 2048
height_px = 1536
pixel_size = 0.00115          # mm/px, nominal object-side k = 3.45 um / 3
bit_depth = 12                # 8, 12 or 16
numerical_aperture = 0.0367   # from the 0.44 mm depth of field: DOF = lambda/NA^2 + e/(M NA)
wavelength = 0.00055          # mm (green)
max_blur = 0.06               # mm, defocus blur sigma is clamped here (~3 mm from focus)
exposure_s = 0.005
transfer_s = 0.008            # a whole frame over the link (USB3); a window: its share of it
row_time_s = 0.00000598       # one sensor row read out (IMX252, 12 bits, 4 lanes); a window
blank_rows = 46               # reads its rows, plus these, while the link carries it
full_well_e = 10500.0         # electrons at full scale
read_noise_e = 2.4            # electrons RMS

[light]                       # fractions of full scale at the set exposure
coaxial = 0.7                 # through the lens: faces square to the camera shine
diffuse = 0.1                 # ring light: every surface
backlight = 0.04              # what is seen past the artifacts
coaxial_exponent = 4.0        # coaxial return falls as cos^p of the face's turn

[errors]                      # sizes and sources: docs/virtual-machine.md
enabled = true                # false: an ideal machine (reading resolutions stay)
scale_ppm = 2.0               # bound of each axis's linear scale error (drawn from seed)
scale_periodic_um = 0.4       # amplitude of its periodic part
repeatability_um = 0.25       # sigma of where an axis comes to rest after a move
table_arcsec = 1.0            # table positioning accuracy (bound)
pixel_size_tolerance = 0.001  # relative bound of true k against nominal
camera_roll_deg = 0.02        # bound of the sensor's roll about the optical axis
pixel_noise = true            # shot and read noise

[simulate]                    # what `rotcal simulate` draws afresh for each trial; the
                              # virtual machine never reads it (docs/simulate.md)
machine = true                # a new machine_seed each trial: every [errors] source redrawn
axis_origin_mm = [0.0, 0.0, 0.0]  # half-widths of a uniform draw about [axis] origin
axis_tilt_deg = 0.0           # above 0: the axis tilts from +Z by up to this, any azimuth
objects = {}                  # by name, e.g. block = { position_mm = [3.0, 3.0],
                              # yaw_deg = 0.1, size_u_mm = [0.0005, 0.0, 0.0005] }
truth = {}                    # a reported value's name = its truth, e.g. X0 = "axis.origin.x"

[[objects]]                   # artifacts standing on the table; repeat for more
kind = "cuboid"               # also "gauge_block" and "cylinder" (a pin)
name = "block"                # unique; defaults: "block", "gauge", "pin"
size = [20.0, 40.0, 30.0]     # cuboid/gauge block: x, y, z extent at table angle 0, mm
                              # (defaults: cuboid 20 x 40 x 30, gauge_block 80 x 35 x 9)
                              # cylinder: [diameter, height] (default [2.0, 25.0])
position = [0.0, 0.0]         # centre of its base, table frame at angle 0, mm from O_R
yaw_deg = 0.0                 # turn about the table axis, away from square
albedo = 1.0                  # reflectance of its surface
texture_rms = 0.05            # faint machined texture, relative RMS
                              # (default 0.025 for a lapped gauge_block)
# cavity = 0.0                # cylinder only: mm, Ø of a hollow along its axis (a blade's)
holes = []                    # drilled round holes, none by default; each one a table:
# [[objects.holes]]           # (after its object's keys)
# name = "H1"                 # unique in the scene
# diameter = 0.8              # mm
# entry = [-10.0, 0.0, 15.0]  # mm, the rim's centre on the surface, in the object's own
#                             # frame (base centre, yaw 0: a cuboid spans x +-size/2)
# direction = [1.0, 0.0, 0.0] # the drill's, into the part, at least 5 deg from the surface
# depth = "through"           # or mm along the axis to a flat bottom
"""

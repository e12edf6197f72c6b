# One z-policy of degree 4 (7 parameters): estimated distance -> desired speed.
degrees: [4]
sigma: 0.02       # exploration standard deviation, m/s
mode: state       # the noisy command is fed back (ARX form, eq. 55), see docs/choices.md

# u = R1(-x) + R2(-angle), both z-policies of degree 10 (19 parameters each, 38 learned).
degrees: [10, 10]
sigma: 2.0        # exploration standard deviation on u, N
mode: output      # noise added to the output, filter states run on the mean (docs/choices.md)

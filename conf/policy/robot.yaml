degrees: [4]
sigma: 0.1
mode: output

# @package _global_
# The paper's sizes (the defaults of the experiment groups).
profile: full

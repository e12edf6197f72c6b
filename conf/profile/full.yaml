# @package _global_
# The paper's sizes (the defaults of the experiment groups).
profile: full   # the profile's name, set by choosing profile=full or profile=smoke (conf/profile/)

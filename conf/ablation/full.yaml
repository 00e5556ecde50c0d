# @package _global_
# The full method: nothing removed.

name: directional
train_maps: 8
eval_map_offset: 1000
params: {}

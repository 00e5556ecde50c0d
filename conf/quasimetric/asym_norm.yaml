head: asym_norm
loss: cost
dim: 64
components: 8
hidden: 128
lr: 1.0e-3
updates_per_iter: 20
batch_size: 256

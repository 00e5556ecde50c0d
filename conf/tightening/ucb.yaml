kind: ucb
z: 1.645
eta: 0.5
m_max: 0.05
fixed_margin: 0.01

kind: pi
alpha: 0.05
eta: 0.5
m_max: null
margin: 0.01

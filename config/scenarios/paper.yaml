# The paper's section 5.2 run: motor start at t = 0, steady state, motor stop at t = 10 s,
# 18 s in all (Figures 8 and 9).
name: paper
description: "Paper section 5.2: start at t = 0, steady state, motor off at t = 10 s, 18 s total"
duration: 18.0
events:
  - {at: 0.0, motor: true}
  - {at: 10.0, motor: false}

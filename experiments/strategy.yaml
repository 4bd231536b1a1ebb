# Which compensation strategy decides the motor torques (thesis chapter 5). `none`: both motors get the same
# torque reference. Each strategy has its own section below, named like the strategy.
strategy:
  name: none

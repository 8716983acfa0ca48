# Three short straight sugar-beet rows for the field rostest (sim_field.test): the robot starts
# on the central row of five and drives it and the two rows to its left.
field: {rows: 5, row_length: 4.0, headland: 3.0}
camera: {rate_hz: 15.0}

# demo.sh: one short row from a start 10 cm off and turned 8 deg.
field: {row_length: 4.0}
start: {lateral: 0.1, heading_deg: 8.0}

# Short straight sugar-beet rows for the closed-loop rostest (everything else: the defaults).
field: {rows: 5, row_length: 5.0, headland: 4.0}
camera: {rate_hz: 15.0}

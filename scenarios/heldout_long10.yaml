# Held-out (exit on long rows): the default field with 10 m rows.
field: {row_length: 10.0}

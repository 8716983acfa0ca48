# Held-out (exit on long rows): the default field with 16 m rows.
field: {row_length: 16.0}

# Held-out (never tuned on): short 3.5 m rows on wet soil: the exit starts after about 1.5 m of
# following, from the +-20 deg starts.
field: {row_length: 3.5, soil: wet}

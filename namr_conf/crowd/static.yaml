# Static environment: no pedestrians (only the map's obstacles).
kind: builtin
name: static
spec: {}

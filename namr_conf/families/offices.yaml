# Held-out family (never in the training mix): corridors lined with offices.
offices: 1.0

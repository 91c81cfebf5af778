"""Study engine: protocols, knockout tournaments, blinding labels, points, normalization."""

"""Analysis of exported study records: aggregation, agreement, preference models, figures."""

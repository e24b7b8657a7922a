"""Aggregated rows and run records for `benchmark.oda_vs_equal_k_grid` (shared by tests)."""


def rows_and_records(entries, scenario="thesis"):
    """``entries``: (method, final K, per-seed mean full returns). Returns (rows, records):
    one aggregated row per method (success 1.0) and one run record per return."""
    rows, records = [], []
    for method, k, returns in entries:
        rows.append({"scenario": scenario, "method": method, "K": k, "success_rate": 1.0,
                     "seeds": len(returns)})
        records += [{"scenario": scenario, "label": method, "method": method,
                     "summary": {"mean_full_return": r}} for r in returns]
    return rows, records

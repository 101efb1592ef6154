"""The trend history: an embedded SQLite database of every bearing's life (stdlib sqlite3).

:class:`~bearing_monitor.history.db.TrendHistory` keeps one row per analysed
window per bearing, keyed by rig (the node's namespace or ``hardware_id``) and
bearing, plus each bearing's tracker state, so a restarted health node
continues its baseline and trend. WAL mode, a versioned schema
(``PRAGMA user_version``), every write one transaction. docs/prognostics.md
section 8 documents the schema.
"""

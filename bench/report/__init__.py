"""What a run writes for readers: tables (csv/tex/md), the summary, the families table, figures."""

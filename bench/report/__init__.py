"""What a run writes for readers: tables (csv/tex/md), summary, families table, figures, the paper's numbers."""

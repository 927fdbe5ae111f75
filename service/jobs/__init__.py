"""Jobs: what a grasp job is (spec), how it runs (execute), the vocabulary and protocol every
backend shares (base), and the two backends: ``local`` (manager, pool, worker, store on one
machine) and ``celery`` (manager, app, records over Redis)."""

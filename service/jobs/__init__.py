"""Jobs: what a grasp job is (spec), how it runs (execute, worker), where it waits (pool), where
it is kept (store), and the manager over them that both servers use."""

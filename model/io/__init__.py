"""Reading user inputs: point clouds and meshes from files or uploaded bytes."""

"""A learned guess of a camera view's unseen back: how deep the object runs behind each seen
point, along the camera's ray (:mod:`.network`, trained by :mod:`.train` on views of the training
objects whose truth is ray-cast on their meshes, :mod:`.dataset`)."""

"""The paced session loop: source, filter, controller, safety, head or brace, task, scene, record."""

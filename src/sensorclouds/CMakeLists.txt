# One target per concept; the core depends on maths and parallelism only.
add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(robot)
add_subdirectory(sim)
add_subdirectory(safety)
add_subdirectory(tools)
add_subdirectory(app)
add_subdirectory(cli)

# Field descriptors: the one list of fields each config struct declares beside itself, from which settings,
# validation, --print-config and checkpoint hyperparameters are derived. Header-only; its refusals are
# vemx::InvalidArgument (vemx_common), typed where the field is known.
# A target of its own rather than a part of vemx_robot: planner, memory and explorer all describe their
# configs with it (and none of them may depend on another), and a field list is no part of the Robot
# interface that robot/ holds.
add_library(vemx_fields INTERFACE)
target_include_directories(vemx_fields INTERFACE include)
target_link_libraries(vemx_fields INTERFACE vemx_common)

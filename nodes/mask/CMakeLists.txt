add_library(mxr_mask STATIC
  mask_ops.cpp
  register.cpp
)
target_link_libraries(mxr_mask PUBLIC mxr_types)

add_library(mxr_eval STATIC
  disparity_metrics.cpp
  mask_metrics.cpp
  register.cpp
)
target_link_libraries(mxr_eval PUBLIC mxr_types mxr_io)

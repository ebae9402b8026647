add_library(mxr_util STATIC
  register.cpp
)
target_link_libraries(mxr_util PUBLIC mxr_types)

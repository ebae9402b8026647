add_library(mxr_interact STATIC
  register.cpp
)
target_link_libraries(mxr_interact PUBLIC mxr_types)

add_library(mxr_io STATIC
  register.cpp
)
target_link_libraries(mxr_io PUBLIC mxr_types)

add_library(mxr_extract STATIC
  register.cpp
)
target_link_libraries(mxr_extract PUBLIC mxr_types)

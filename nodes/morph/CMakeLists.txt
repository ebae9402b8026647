add_library(mxr_morph STATIC
  morph.cpp
  register.cpp
)
target_link_libraries(mxr_morph PUBLIC mxr_types)

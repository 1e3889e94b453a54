# compassd_config: the TOML config file — schema, parsing, validation, error
# messages that name FILE:LINE. Depends on the core option structs and toml++.
find_package(tomlplusplus 3 REQUIRED)

add_library(compassd_config
  config_loader.cc          # LoadConfigFile, ParseConfigString, FormatConfig, ...
  config_schema.cc          # the table: one entry per key
)
target_include_directories(compassd_config PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_link_libraries(compassd_config
  PUBLIC compassd_core compassd_geomag Eigen3::Eigen
  PRIVATE tomlplusplus::tomlplusplus)

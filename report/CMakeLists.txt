# report/: pictures for reports (a Cairo canvas, PNG output, time-series charts) and recordings
# (MCAP with Foxglove's schemas).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(ZLIB REQUIRED)

# Foxglove's JSON schemas (report/schemas/foxglove.*.json) embedded as strings.
file(GLOB HCM_SCHEMA_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/schemas/foxglove.*.json)
set(HCM_SCHEMA_ENTRIES "")
foreach(schema_file ${HCM_SCHEMA_FILES})
  get_filename_component(schema_name ${schema_file} NAME_WLE)
  file(READ ${schema_file} schema_text)
  string(STRIP "${schema_text}" schema_text)
  string(APPEND HCM_SCHEMA_ENTRIES "      {\"${schema_name}\", R\"hcmschema(${schema_text})hcmschema\"},\n")
endforeach()
configure_file(src/foxglove_schemas.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/foxglove_schemas.cpp @ONLY)

hcm_add_module(report SOURCES src/canvas.cpp src/chart.cpp src/mcap_writer.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/foxglove_schemas.cpp PRIVATE_DEPS PkgConfig::CAIRO PkgConfig::ZSTD ZLIB::ZLIB)

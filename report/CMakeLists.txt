# report/: pictures for reports (canvas with a built-in font, PNG output, time-series charts).
find_package(PNG REQUIRED)
hcm_add_module(report SOURCES src/canvas.cpp src/chart.cpp PRIVATE_DEPS PNG::PNG)

# Devices layer tests (label `devices`; those reading ../shared/data/hid also `shared-data`).
ablate_add_test(devices_descriptor_test SOURCES descriptor_test.cpp LIBS ablate::devices LABELS devices)
ablate_add_test(devices_tool_test SOURCES tool_test.cpp LIBS ablate::devices LABELS devices)
ablate_add_test(devices_fixture_test SOURCES fixture_test.cpp LIBS ablate::devices LABELS "devices;shared-data")

# ablate::devices — tool devices producing plain ToolState values (see devices/README.md).

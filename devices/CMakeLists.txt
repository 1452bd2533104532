# ablate::devices — tool devices producing plain ToolState values. Sees the engine only
# through ablate::tool_state.

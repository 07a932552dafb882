# tools: the sample-scene generator

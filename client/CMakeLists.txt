# client/: (filled by the service issue)

# proto/: (filled by the service issue)

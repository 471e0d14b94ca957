"""Save one frame of an MP4 as a PNG: ``python scripts/still.py VIDEO.mp4 SECONDS OUT.png``."""

import sys

import av
import cv2

video, seconds, out = sys.argv[1], float(sys.argv[2]), sys.argv[3]
with av.open(video) as container:
    stream = container.streams.video[0]
    for frame in container.decode(stream):
        if frame.time is not None and frame.time >= seconds:
            cv2.imwrite(out, cv2.cvtColor(frame.to_ndarray(format="rgb24"), cv2.COLOR_RGB2BGR))
            break
    else:
        sys.exit(f"{video} is shorter than {seconds} s")
print(out)

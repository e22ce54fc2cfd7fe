"""The UDP ports ground control uses, PX4 SITL's layout: MAVSDK and the offboard API of instance i
(Cobot i+1) on 14540+i, QGroundControl on 14550; the homebase's own ends of those links (PX4
SITL's local ports 14580+i and 18570). The homebase serves them; ground programs and benchmarks
find the swarm with them."""

API_LOCAL_BASE = 14580
API_REMOTE_BASE = 14540
GCS_LOCAL_PORT = 18570
GCS_REMOTE_PORT = 14550

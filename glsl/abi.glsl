// Generated from vkparallax/render/abi.py by `make shaders`: do not edit.
// Feature bits (FLAGS), method ids (METHOD), specialization constant ids.
#ifndef VKPARALLAX_ABI
#define VKPARALLAX_ABI
#define F_BUMP 1
#define F_PARALLAX 2
#define F_SPECULAR 4
#define F_PHONG 8
#define F_FIXED_STEP 16
#define F_AUX 32
#define F_SHADOW_HARD 64
#define F_SHADOW_SOFT 128
#define F_SILHOUETTE 256
#define F_SAMPLES_FOOTPRINT 512
#define F_PBR 16384
#define F_MAG 1024
#define F_SHARED_LOD 2048
#define F_BAND 4096
#define F_HEIGHT16 8192
#define F_RADIANCE 32768
#define F_ORM16 65536
#define F_COLOR16 131072
#define M_POM 0
#define M_OFFSET 1
#define M_STEEP 2
#define M_RELIEF 3
#define M_SECANT 4
#define M_CONE 5
#define M_EXACT 6
#define SPEC_FLAGS 0
#define SPEC_METHOD 1
#define SPEC_PASS 2
#define SPEC_LOCAL 3
#define SPEC_PIXELS 4
#define SPEC_LEVEL0 5
#define SPEC_SHAPE 6
#define SHAPE_QUAD 0
#define SHAPE_SPHERE 1
#define SHAPE_CUBE 2
#define SHAPE_CYLINDER 3
#define SHAPE_TORUS 4
#define SEG_WIDTH 8u
#define RENDER_LOCAL 128u
#define CLASSIFY_LOCAL 64
#define PASS_COUNT 0
#define PASS_FINALIZE 1
#define PASS_SCATTER 2
#define SHAPE_CLASSIFY 0
#define SHAPE_SHADE 1
#define MAX_BANDS 16u
#define CAT_MAG 16u
#define CAT_GENERAL 17u
#define N_CATS 18u
#define REC_STRIDE 256u
#define CONE_LOCAL 8
#define ENV_DEGREE 2
#define ENV_TERMS 9
#endif

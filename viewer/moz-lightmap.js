/**
 * MOZ_lightmap support for three.js's GLTFLoader.
 *
 * GLTFLoader does not know the `MOZ_lightmap` material extension (Mozilla Hubs) and
 * ignores it without a warning. This plugin reads it:
 *
 *     "extensions": { "MOZ_lightmap": { "index": 0, "texCoord": 1, "intensity": 4.47 } }
 *
 * and sets, on the three.js material,
 *
 *     material.lightMap          = <texture `index`>, colorSpace SRGBColorSpace,
 *                                  channel = texCoord (TEXCOORD_1 arrives as the `uv1` attribute)
 *     material.lightMapIntensity = intensity            (default 1)
 *
 * With this, three.js adds `decode_sRGB(texel) * intensity` to the irradiance E (W/m²) of the
 * surface, and a Lambertian surface sends out albedo·E/π, the same convention as kiln's baker.
 * The light map carries all the diffuse light, direct included: add no three.js lights.
 *
 * Encodings (the texture's `extras.kiln.transfer`, `kiln bake --glb-encoding`):
 *
 *   "sRGB" (default): E = decode_sRGB(rgb) * intensity, three.js's own light-map formula.
 *   "RGBM": E = decode_sRGB(rgb) * alpha * intensity. The plugin marks such a texture
 *           (`texture.userData.kilnTransfer = 'RGBM'`) and patches the light-map line of the
 *           shader of every light-mapped material (`onBeforeCompile`), for whatever material
 *           holds the texture at compile time; set `material.needsUpdate = true` after
 *           swapping `lightMap` between encodings.
 *
 * Usage:
 *
 *     import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
 *     import { MozLightmapPlugin } from './moz-lightmap.js';
 *
 *     const loader = new GLTFLoader();
 *     loader.register( ( parser ) => new MozLightmapPlugin( parser ) );
 *     // or, to show exactly what the baker computed (see below):
 *     loader.register( ( parser ) => new MozLightmapPlugin( parser, { material: 'lambert' } ) );
 *
 * Options:
 *
 *   material: 'standard' (default) keeps GLTFLoader's MeshStandardMaterial. Its diffuse term is
 *             scaled by one minus a Fresnel reflectance of about 4%, so with light maps alone a
 *             surface shows 1.5% (head-on) to about 4% (grazing) less than the bake.
 *             'lambert' replaces every light-mapped material, after loading, by a
 *             MeshLambertMaterial with the same colour, map, light map, emissive colour, map
 *             and intensity (KHR_materials_emissive_strength), AO, normal and alpha settings.
 *             It shows what the baker computed (within 0.2%). Materials without MOZ_lightmap
 *             are left alone unless `lambertAll` is true.
 *   lambertAll: with material 'lambert', replace every MeshStandardMaterial, light-mapped or
 *             not (default false).
 *
 * Notes:
 *   - The replacement happens in `afterRoot`, so it applies to `gltf.scene` / `gltf.scenes`.
 *     `parser.getDependency( 'material', i )` called later still returns the original
 *     MeshStandardMaterial; `parser.associations` is updated for the new materials.
 *   - KHR_texture_transform inside the MOZ_lightmap texture info is honoured (the texture is
 *     assigned through `parser.assignTexture`, as GLTFLoader does for its own maps).
 *   - Materials with KHR_materials_unlit never reach the plugin (GLTFLoader skips plugins for
 *     them); unlit surfaces ignore light maps anyway.
 */

import { Material, MeshLambertMaterial, MeshStandardMaterial, SRGBColorSpace, ShaderChunk } from 'three';

export const MOZ_LIGHTMAP = 'MOZ_lightmap';

/** three.js's light-map line, and the same line decoding RGBM (rgb × alpha). */
const LIGHTMAP_LINE = 'vec3 lightMapIrradiance = lightMapTexel.rgb * lightMapIntensity;';
const RGBM_LINE = 'vec3 lightMapIrradiance = lightMapTexel.rgb * lightMapTexel.a * lightMapIntensity;';

/** Whether `material`'s current light map is RGBM-encoded (marked by the plugin). */
function hasRgbmLightMap( material ) {

	return material.lightMap?.userData?.kilnTransfer === 'RGBM';

}

/**
 * Makes `material` decode an RGBM light map (rgb × alpha × intensity) whenever the light map
 * it holds at compile time is marked RGBM; other light maps compile as three.js's own.
 *
 * @param {Material} material
 */
export function decodeRgbmLightMaps( material ) {

	if ( material.userData.kilnRgbmDecode ) return;
	material.userData.kilnRgbmDecode = true;
	const chunk = ShaderChunk.lights_fragment_maps;
	if ( ! chunk.includes( LIGHTMAP_LINE ) ) {

		console.warn( 'MozLightmapPlugin: this three.js has another light-map shader chunk; RGBM light maps will read too dark.' );
		return;

	}

	const onBeforeCompile = material.onBeforeCompile;
	const cacheKey = material.customProgramCacheKey;
	material.onBeforeCompile = function ( shader, renderer ) {

		onBeforeCompile.call( this, shader, renderer );
		if ( ! hasRgbmLightMap( this ) ) return;
		shader.fragmentShader = shader.fragmentShader.replace(
			'#include <lights_fragment_maps>',
			chunk.replace( LIGHTMAP_LINE, RGBM_LINE ) );

	};

	material.customProgramCacheKey = function () {

		return cacheKey.call( this ) + ( hasRgbmLightMap( this ) ? '|kiln-rgbm' : '' );

	};

}

export class MozLightmapPlugin {

	/**
	 * @param {GLTFParser} parser  the parser GLTFLoader hands to `register` callbacks
	 * @param {{ material?: 'standard' | 'lambert', lambertAll?: boolean }} [options]
	 */
	constructor( parser, options = {} ) {

		this.parser = parser;
		this.name = MOZ_LIGHTMAP;

		const material = options.material ?? 'standard';
		if ( material !== 'standard' && material !== 'lambert' ) {

			throw new Error( `MozLightmapPlugin: material must be 'standard' or 'lambert', not '${ material }'` );

		}

		this.material = material;
		this.lambertAll = options.lambertAll === true;

	}

	/** The MOZ_lightmap definition of glTF material `materialIndex`, or null. */
	_lightmapDef( materialIndex ) {

		const materialDef = this.parser.json.materials?.[ materialIndex ];
		return materialDef?.extensions?.[ this.name ] ?? null;

	}

	/** GLTFLoader hook: called for every (non-unlit) material while its parameters are built. */
	extendMaterialParams( materialIndex, materialParams ) {

		const ext = this._lightmapDef( materialIndex );
		if ( ext === null ) return Promise.resolve();

		if ( typeof ext.index !== 'number' ) {

			console.warn( `MozLightmapPlugin: material ${ materialIndex } has MOZ_lightmap without a texture index; ignored.` );
			return Promise.resolve();

		}

		materialParams.lightMapIntensity = ext.intensity ?? 1.0;

		// assignTexture fetches the texture with parser.getDependency( 'texture', index ), clones
		// it and sets `channel` when texCoord > 0 (the clone shares the image and the GPU
		// upload), applies KHR_texture_transform, and sets the colour space.
		const mapDef = { index: ext.index, texCoord: ext.texCoord ?? 0, extensions: ext.extensions };
		const transfer = this.parser.json.textures?.[ ext.index ]?.extras?.kiln?.transfer ?? 'sRGB';
		return this.parser.assignTexture( materialParams, 'lightMap', mapDef, SRGBColorSpace ).then( ( texture ) => {

			if ( texture && transfer === 'RGBM' ) texture.userData.kilnTransfer = 'RGBM';
			return texture;

		} );

	}

	/**
	 * GLTFLoader hook: called once the scenes are built. Replaces materials when asked, and
	 * lets every light-mapped material decode RGBM light maps.
	 */
	afterRoot( result ) {

		if ( this.material === 'lambert' ) this._toLambert( result );

		for ( const scene of result.scenes ) {

			scene.traverse( ( object ) => {

				const materials = Array.isArray( object.material ) ? object.material : [ object.material ];
				for ( const material of materials ) {

					if ( material?.lightMap ) decodeRgbmLightMaps( material );

				}

			} );

		}

		return null;

	}

	/** Replaces the light-mapped (or, with `lambertAll`, every) MeshStandardMaterial by Lambert. */
	_toLambert( result ) {

		const parser = this.parser;
		const replaced = new Map(); // original material -> its MeshLambertMaterial

		const convert = ( material ) => {

			if ( ! ( material instanceof MeshStandardMaterial ) ) return material;

			const ref = parser.associations.get( material );
			const index = ref?.materials;
			const lightMapped = index !== undefined && this._lightmapDef( index ) !== null;
			if ( ! lightMapped && ! this.lambertAll ) return material;

			let lambert = replaced.get( material );
			if ( lambert === undefined ) {

				lambert = toLambert( material );
				replaced.set( material, lambert );
				if ( ref !== undefined ) parser.associations.set( lambert, ref );

			}

			return lambert;

		};

		for ( const scene of result.scenes ) {

			scene.traverse( ( object ) => {

				if ( ! object.material ) return;
				object.material = Array.isArray( object.material )
					? object.material.map( convert )
					: convert( object.material );

			} );

		}

		for ( const material of replaced.keys() ) material.dispose();

	}

}

/**
 * A MeshLambertMaterial showing what `standard` shows under light maps alone, without its
 * Fresnel loss: same colour, maps, light map, emissive, AO, normal/bump, alpha and render state.
 * Metalness, roughness and their maps are dropped (Lambert has none).
 *
 * @param {MeshStandardMaterial} standard
 * @returns {MeshLambertMaterial}
 */
export function toLambert( standard ) {

	const lambert = new MeshLambertMaterial();

	// Render state, name, side, transparency, alpha test, vertex colours, userData, ...
	// (Material.prototype.copy only touches the properties every material has.)
	Material.prototype.copy.call( lambert, standard );

	lambert.color.copy( standard.color );
	lambert.map = standard.map;

	lambert.lightMap = standard.lightMap;
	lambert.lightMapIntensity = standard.lightMapIntensity;

	lambert.aoMap = standard.aoMap;
	lambert.aoMapIntensity = standard.aoMapIntensity;

	lambert.emissive.copy( standard.emissive );
	lambert.emissiveMap = standard.emissiveMap;
	lambert.emissiveIntensity = standard.emissiveIntensity;

	lambert.bumpMap = standard.bumpMap;
	lambert.bumpScale = standard.bumpScale;

	lambert.normalMap = standard.normalMap;
	lambert.normalMapType = standard.normalMapType;
	lambert.normalScale.copy( standard.normalScale );

	lambert.displacementMap = standard.displacementMap;
	lambert.displacementScale = standard.displacementScale;
	lambert.displacementBias = standard.displacementBias;

	lambert.alphaMap = standard.alphaMap;

	lambert.wireframe = standard.wireframe;
	lambert.wireframeLinewidth = standard.wireframeLinewidth;
	lambert.flatShading = standard.flatShading;
	lambert.fog = standard.fog;

	return lambert;

}

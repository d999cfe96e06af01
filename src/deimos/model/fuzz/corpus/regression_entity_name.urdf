<robot name="m">
  c"/><link name="ÿÿÿÿÿÿÿÿÿÿÿÿ&ÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿAÿÿd"><visual><geometry><sphere radius="0.1"/></geometry> 1"/erial namul"/></visual></link>
 </robot>
